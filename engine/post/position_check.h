// The image positions a prompt states, and the check of each target's box against them:
//
//   PositionConstraints c = ParsePositionConstraints("the two leftmost boats");
//   std::vector<PositionVerdict> v = CheckPositions(c, answers, frame_width);
//
// Why: the shipped network reads "on the left" and "the leftmost" poorly (AP50 on the
// prompts that say where to look is about 16 points below the rest; docs/model-card.md),
// while a box's place in the frame is exact. A box in the right third of the frame is
// unlikely to be "the boat on the left", and "the leftmost" is an order the boxes give
// directly. Like the radar check, it lowers scores and never adds a box.
//
// Recognised (English, case-insensitive): "on / to / in / off the left", "on / to / off
// our left", "on the far left" (also "... left side", "... left part of the view", "... of
// us"), the same with right; port and starboard for left and right (a bow camera's
// sides): "to port", "off our port bow", "on the starboard side", not "in the port"; "in
// the middle / center / centre", "straight / dead / directly ahead" (not "right ahead":
// "on the right ahead of us" is the right); not right after "not", and not when "of"
// follows and names something other than the view or us ("to the left of the bridge" is
// relative to the bridge); regions that disagree cancel. Order: leftmost / rightmost
// ("left-most", "the furthest left", "farthest to the right"), with a count ("the two
// leftmost").
//
// The regions are the thirds of the frame's width by the box's centre, the convention of
// the synthetic WaterVG generator (tools/synth); a real annotation's may differ.
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include "engine/post/check_verdict.h"

namespace potamoi::engine::post {

enum class ImageSide { kNone, kLeft, kCenter, kRight };
enum class SideOrder { kNone, kLeftmost, kRightmost };

struct PositionConstraints {
  ImageSide side = ImageSide::kNone;
  SideOrder order = SideOrder::kNone;
  int order_count = 1;  // "the three leftmost": 3

  bool empty() const { return side == ImageSide::kNone && order == SideOrder::kNone; }
};

PositionConstraints ParsePositionConstraints(std::string_view prompt);

// One target as the check sees it: its score and its box's left and right edge, in the
// frame's pixels.
struct PositionAnswer {
  float score = 0;
  float x1 = 0, x2 = 0;
};

// Chosen on the same 2,500-prompt validation set as the radar check's values; the
// surface is flat around them (docs/engine.md). A model file may carry its own
// (rec_head.position_*; docs/model-format.md §5).
struct PositionCheckParams {
  // Score factor of a target whose box centre lies outside the prompt's third.
  float mismatch_factor = 0.1f;
  // Under an order, the candidates (no mismatch, score >= order_candidate_ratio x the
  // best) outside the order_count leftmost / rightmost by box centre get order_factor.
  float order_factor = 0.3f;
  float order_candidate_ratio = 0.1f;
};

// The third of a frame `frame_width` pixels wide that a box centre at `center_x` lies in.
ImageSide SideOf(float center_x, float frame_width);

// One verdict per target, in the targets' order (mismatch: outside the prompt's third;
// outside_order: a candidate outside the k leftmost / rightmost).
using PositionVerdict = CheckVerdict;
std::vector<PositionVerdict> CheckPositions(const PositionConstraints& constraints,
                                            std::span<const PositionAnswer> targets,
                                            float frame_width,
                                            const PositionCheckParams& params = {});

}  // namespace potamoi::engine::post
