// The radar constraints a prompt states, and the check of each target's radar answer
// against them:
//
//   RadarConstraints c = ParseRadarConstraints("the two nearest boats approaching us");
//   std::vector<RadarVerdict> v = CheckRadarAnswers(c, answers);  // score *= v[i].factor
//
// Why: the network's radar fusion does not read range or motion for the prompt (the
// shipped model scores the same without radar points; docs/model-card.md), while the
// radar answer of each box (the nearest cluster of its points) is accurate to a median
// 0.4 m and 0.03 m/s. A box whose own measurements contradict "within 30 meters" or
// "approaching us" is unlikely to be a referred target, and "the nearest" is a ranking
// the radar measures directly. The check lowers scores; it never adds a box.
//
// Recognised (English, case-insensitive): distance bounds with a unit (m, meters, metres,
// km) after "within", "less / closer / nearer than", "no more / farther / further than",
// "under", "at most", "up to" (an upper bound) or "farther / further / more / greater
// than", "beyond", "over", "at least" (a lower bound), "between A and B", "A to B";
// motion: approaching / coming or heading toward us / moving or coming closer / heading
// or coming our way / coming at us / heading for us / closing in; moving / heading /
// sailing / going away, receding; stationary / not moving / standing still / at rest /
// static / motionless / anchored / moored; order: nearest / closest, farthest / furthest /
// most distant, optionally with a count ("the two nearest"), not "nearest to <something>"
// nor "furthest left" (a place in the frame: position_check.h); crossing: crossing /
// across our bow, path or course ("the crossing" without a target noun after it is a
// place: "waiting at the crossing"); speeds: "faster / quicker / more / greater than",
// "above", "over", "at least", "exceeding" N m/s (mps, meters / metres per second, km/h,
// kph, km per hour, knots / kn / kt), and the order fastest / quickest / speediest ("the
// two fastest"). The radar measures the radial velocity only, the speed's component along
// the beam, so speeds and crossing are checked by what one radial velocity does say:
// under a speed bound or "the fastest" a target with |v| below the stationary tolerance
// most likely stands still (a milder factor: a target crossing the beam looks the same); a
// crossing target hardly moves along the beam, so "crossing" contradicts a fast radial
// velocity; "the fastest" orders the candidates by |v|, a lower bound of each one's speed.
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include "engine/post/check_verdict.h"

namespace potamoi::engine::post {

enum class MotionConstraint { kNone, kApproaching, kMovingAway, kStationary, kCrossing };
// kFastest orders by |radial velocity|, the others by range.
enum class RangeOrder { kNone, kNearest, kFarthest, kFastest };

struct RadarConstraints {
  float max_range_m = -1, min_range_m = -1;  // < 0: none
  float min_speed_mps = -1;                  // "faster than 2 m/s": 2; < 0: none
  MotionConstraint motion = MotionConstraint::kNone;
  RangeOrder order = RangeOrder::kNone;
  int order_count = 1;  // "the three nearest": 3

  bool empty() const {
    return max_range_m < 0 && min_range_m < 0 && min_speed_mps < 0 &&
           motion == MotionConstraint::kNone && order == RangeOrder::kNone;
  }
};

RadarConstraints ParseRadarConstraints(std::string_view prompt);

// One target as the check sees it; point_count 0 means no radar answer (never penalised).
struct RadarAnswer {
  float score = 0;
  int point_count = 0;
  float range_m = 0, velocity_mps = 0;
};

// Chosen for the shipped model on a 2,500-prompt validation set (docs/engine.md, radar
// check); a model file may carry its own (rec_head.radar_*; docs/model-format.md §5).
struct RadarCheckParams {
  // Score factor of a target whose range or motion contradicts the prompt.
  float mismatch_factor = 0.1f;
  // |radial velocity| below it is "not moving"; approaching needs v < -it, away v > it.
  // The synthetic generator's stationary limit, about 10x the radar answers' median error.
  float velocity_tolerance_mps = 0.3f;
  // Under an order ("the nearest"), the candidates are the targets with a radar answer,
  // no mismatch and a score at least `order_candidate_ratio` x the best score; those
  // outside the order_count best in range get `order_factor`.
  float order_factor = 0.3f;
  float order_candidate_ratio = 0.1f;
  // Under a speed bound or "the fastest", the factor of a target with |v| below
  // velocity_tolerance_mps (likely stationary, or crossing the beam).
  float slow_factor = 0.3f;
  // Under "crossing", a target with |v| above it moves along the beam: a mismatch.
  float crossing_max_radial_mps = 0.8f;
};

// What the check does to one target (mismatch: its range or motion contradicts a bound;
// outside_order: a candidate outside the k nearest / farthest).
using RadarVerdict = CheckVerdict;

// One verdict per target, in the targets' order.
std::vector<RadarVerdict> CheckRadarAnswers(const RadarConstraints& constraints,
                                            std::span<const RadarAnswer> targets,
                                            const RadarCheckParams& params = {});

}  // namespace potamoi::engine::post
