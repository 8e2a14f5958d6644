// How many targets a prompt asks for, and the check of the answer's length against it:
//
//   int k = ParseTargetCount("the red boat approaching us");   // 1: a singular noun
//   std::vector<CountVerdict> v = CheckCount(k, scores);        // after the other checks
//
// Why: a referring expression in the singular ("the boat on the left", "which kayak is
// moving away?") names one target, "the two nearest buoys" two, yet the network often
// answers with several boxes of similar scores. Beyond the k best (by score after the
// other checks) every box gets `beyond_factor`: it stays in the answer's ranking below
// the k, and a request's score threshold cuts more of them. Like the other checks it
// never adds a box; a plural without a number ("the boats", "all the buoys", "every one
// of the kayaks") sets no count.
//
// The head noun is the first of the waterway nouns the check knows (boat, ship, vessel,
// buoy, kayak, canoe, sailor, person, pier, pillar, barge, dinghy, ferry, yacht, piece and
// bit of rubbish, bottle, ..., singular and plural): English only; a prompt with none of
// them sets no count. A number word or numeral up to six words before it ("the two
// nearest red boats", "those 3 buoys") is the count, unless "of" follows it ("one of the
// boats") or a unit does ("30 m").
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include "engine/post/check_verdict.h"

namespace potamoi::engine::post {

// The number of targets the prompt names: k >= 1, or 0 when it does not say.
int ParseTargetCount(std::string_view prompt);

// Chosen on the 2,500-prompt validation set the other checks' values came from
// (docs/engine.md). A model file may carry its own (rec_head.count_beyond_factor;
// docs/model-format.md §5).
struct CountCheckParams {
  float beyond_factor = 0.5f;  // score factor of a target after the k best
};

// One verdict per target, in the targets' order (outside_order: not among the `count`
// best scores; ties keep the targets' order). count 0 passes every target.
using CountVerdict = CheckVerdict;
std::vector<CountVerdict> CheckCount(int count, std::span<const float> scores,
                                     const CountCheckParams& params = {});

}  // namespace potamoi::engine::post
