// What a prompt check (radar_check.h, position_check.h) does to one target, and the order
// rule both checks share ("the two nearest", "the leftmost").
#pragma once

#include <algorithm>
#include <span>
#include <vector>

namespace potamoi::engine::post {

struct CheckVerdict {
  float factor = 1;            // its score's multiplier (1: it passes)
  bool mismatch = false;       // its measurement contradicts a bound of the prompt
  bool outside_order = false;  // a candidate outside the order's first `keep`
};

// Under an order, the candidates are the targets that are `eligible(i)`, have no mismatch
// and score (`score(i)` times their factor) at least `candidate_ratio` x the best; those
// after the
// `keep` first by `less(a, b)` (stable: the network's order among equals) get
// `order_factor`. Why a ratio: boxes far below the best are not in the running, and
// letting them in would lower the best box for a duplicate's sake.
template <class Score, class Eligible, class Less>
void LowerOutsideOrder(int keep, float order_factor, float candidate_ratio, Score score,
                       Eligible eligible, Less less, std::span<CheckVerdict> verdicts) {
  float best = 0;
  for (size_t i = 0; i < verdicts.size(); ++i) best = std::max(best, score(i) * verdicts[i].factor);
  std::vector<size_t> candidates;
  for (size_t i = 0; i < verdicts.size(); ++i) {
    if (eligible(i) && !verdicts[i].mismatch &&
        score(i) * verdicts[i].factor >= candidate_ratio * best)
      candidates.push_back(i);
  }
  const size_t k = static_cast<size_t>(std::max(keep, 1));
  if (candidates.size() <= k) return;
  std::stable_sort(candidates.begin(), candidates.end(), less);
  for (size_t j = k; j < candidates.size(); ++j) {
    verdicts[candidates[j]].factor *= order_factor;
    verdicts[candidates[j]].outside_order = true;
  }
}

}  // namespace potamoi::engine::post
