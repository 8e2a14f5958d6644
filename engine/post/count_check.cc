#include "engine/post/count_check.h"

#include <algorithm>
#include <array>
#include <numeric>
#include <string>

#include "engine/post/prompt_words.h"

namespace potamoi::engine::post {
namespace {

constexpr size_t kCountReach = 6;  // words a count may stand before its noun

bool UnitWord(const PromptTokens& t, size_t i) {
  for (std::string_view u : {"m", "meter", "meters", "metre", "metres", "km", "m/s", "knots", "kn",
                             "s", "seconds", "percent"})
    if (WordIs(t, i, u)) return true;
  return false;
}

}  // namespace

int ParseTargetCount(std::string_view prompt) {
  const PromptTokens t = LexPrompt(prompt);
  for (size_t i = 0; i < t.size(); ++i) {
    const int number = TargetNounNumber(t[i].word);
    if (number == 0) continue;
    for (size_t back = 1; back <= kCountReach && back <= i; ++back) {
      const size_t j = i - back;
      const int k = CountWord(t[j]);
      if (k > 0 && !WordIs(t, j + 1, "of") && !UnitWord(t, j + 1)) return k;
    }
    return number > 0 ? 1 : 0;
  }
  return 0;
}

std::vector<CountVerdict> CheckCount(int count, std::span<const float> scores,
                                     const CountCheckParams& params) {
  std::vector<CountVerdict> v(scores.size());
  if (count <= 0 || scores.size() <= static_cast<size_t>(count)) return v;
  std::vector<size_t> order(scores.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return scores[a] > scores[b]; });
  for (size_t r = static_cast<size_t>(count); r < order.size(); ++r) {
    v[order[r]].factor = params.beyond_factor;
    v[order[r]].outside_order = true;
  }
  return v;
}

}  // namespace potamoi::engine::post
