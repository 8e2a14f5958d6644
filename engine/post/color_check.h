// The colour a prompt asks for, and the check of each target's pixels against it:
//
//   ColorName c = ParseColor("the red boat approaching us");      // kRed
//   ColorMap map = MapColor(content_rgb, c, scale_x, scale_y);      // in Prepare
//   std::vector<ColorVerdict> v = CheckColors(map, answers);        // after the network
//
// Why: the shipped network often boxes an object of the prompt's category in another
// colour (AP50 on the prompts that name a colour is about 10 points below the rest;
// docs/model-card.md), while a box's pixels say plainly whether it is red. Like the radar
// and position checks it lowers scores and never adds a box.
//
// Pixels are named by OpenCV's HSV (H 0-179, S and V 0-255): V < 50 black; else S < 70
// white (V >= 175) or grey; else by hue: red (< 6 or >= 165), brown (< 20, V < 150),
// orange (< 20), yellow (< 34), green (< 85), blue (< 135), none (purple, pink). A box's
// share of the colour is that of its pixels less that of the ring around it (the box
// grown by half its size and 2 pixels on each side), so water or sky of the same colour
// does not count. The check is relative: among the candidates (score >= candidate_ratio
// x the best) the best share must reach min_share, or the frame is judged too dark or
// grey to tell colours and nothing is lowered; then every target whose share is below
// share_ratio x that best gets mismatch_factor.
//
// Recognised (English, case-insensitive): red, orange, yellow, green, blue, brown, white,
// grey / gray, black; not right after "not", "no", "non"; not after a relation word
// ("near", "next", "beside", "behind", "with", "than", ...: "the boat next to the red
// buoy" names a landmark's colour); two different colours cancel ("the red and white
// boat").
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "engine/post/check_verdict.h"

namespace cv {
class Mat;
}

namespace potamoi::engine::post {

enum class ColorName : uint8_t {
  kNone,
  kRed,
  kOrange,
  kYellow,
  kGreen,
  kBlue,
  kBrown,
  kWhite,
  kGrey,
  kBlack
};

ColorName ParseColor(std::string_view prompt);

// The name of one pixel by its OpenCV HSV values (see above).
ColorName NameOfHsv(int hue, int saturation, int value);

// The pixels of one colour in the frame as the model sees it: the frame resized to the
// model's content size (no letterbox padding), 1 where a pixel has the colour.
struct ColorMap {
  int width = 0, height = 0;
  double scale_x = 0, scale_y = 0;  // content pixels per frame pixel
  std::vector<uint8_t> hits;        // width x height, row-major

  bool empty() const { return hits.empty(); }
};

// `content_rgb`: 8-bit RGB, 3 channels. kNone gives an empty map.
ColorMap MapColor(const cv::Mat& content_rgb, ColorName color, double scale_x, double scale_y);

// One target as the check sees it: its score and box (x1, y1, x2, y2 in frame pixels).
struct ColorAnswer {
  float score = 0;
  std::array<float, 4> box{};
};

// Chosen on the 2,500-prompt validation set the other checks' values came from; flat
// around them (docs/engine.md). A model file may carry its own (rec_head.color_*;
// docs/model-format.md §5).
struct ColorCheckParams {
  float mismatch_factor = 0.1f;  // score factor of a target in another colour
  float share_ratio = 0.25f;     // below this x the best candidate's share: another colour
  float min_share = 0.2f;        // the best candidate's share needed to judge at all
  float candidate_ratio = 0.1f;  // candidates score >= this x the best
};

// Each box's share of the map's colour, less its ring's, at least 0 (0 for a box outside
// the frame).
std::vector<double> ObjectShares(const ColorMap& map, std::span<const ColorAnswer> targets);

// One verdict per target, in the targets' order (mismatch: another colour).
using ColorVerdict = CheckVerdict;
std::vector<ColorVerdict> CheckColors(const ColorMap& map, std::span<const ColorAnswer> targets,
                                      const ColorCheckParams& params = {});

}  // namespace potamoi::engine::post
