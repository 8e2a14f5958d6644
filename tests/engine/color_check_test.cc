// engine/post/color_check: what colour a prompt names, how pixels are named, and which
// targets' boxes hold another colour.
#include "engine/post/color_check.h"

#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "opencv2/core/mat.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/engine/check_tables.h"

namespace potamoi::engine::post {
namespace {

// The tables both implementations are held to (the Python mirror's test is
// tools/reference/tests/test_color_check.py), written by hand.
using testing::CheckTable;

ColorName Named(const std::string& name) {
  static const std::vector<std::string> kNames = {"none", "red",   "orange", "yellow", "green",
                                                  "blue", "brown", "white",  "grey",   "black"};
  for (size_t i = 0; i < kNames.size(); ++i)
    if (kNames[i] == name) return static_cast<ColorName>(i);
  ADD_FAILURE() << "unknown colour " << name;
  return ColorName::kNone;
}

TEST(ParseColor, ThePhraseTable) {
  const nlohmann::json cases = CheckTable("POTAMOI_COLOR_CHECK_PHRASES");
  ASSERT_GE(cases.size(), 20u);
  for (const nlohmann::json& e : cases) {
    const std::string prompt = e["prompt"];
    EXPECT_EQ(ParseColor(prompt), e.contains("color") ? Named(e["color"]) : ColorName::kNone)
        << prompt;
  }
}

TEST(ParseColor, AnyTextIsSafe) {
  EXPECT_EQ(ParseColor(""), ColorName::kNone);
  EXPECT_EQ(ParseColor(" ..//--  \t\n"), ColorName::kNone);
  EXPECT_EQ(ParseColor("le bateau \xc3\xa0 rouge"), ColorName::kNone);
  EXPECT_EQ(ParseColor(std::string(5000, '9') + " red"), ColorName::kRed);
}

// One RGB pixel through OpenCV's RGB -> HSV, as MapColor converts a frame.
ColorName NameOfRgb(int r, int g, int b) {
  cv::Mat rgb(1, 1, CV_8UC3, cv::Scalar(r, g, b)), hsv;
  cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV);
  const cv::Vec3b p = hsv.at<cv::Vec3b>(0, 0);
  return NameOfHsv(p[0], p[1], p[2]);
}

TEST(NameOfHsv, ThePixelTable) {
  const nlohmann::json cases = CheckTable("POTAMOI_COLOR_CHECK_PIXELS");
  ASSERT_GE(cases.size(), 9u);
  for (const nlohmann::json& e : cases) {
    const std::vector<int> c = e["rgb"];
    EXPECT_EQ(NameOfRgb(c[0], c[1], c[2]), Named(e["name"])) << e.dump();
  }
}

// A 40 x 20 frame of grey water with a red block at x 0-9 and a blue one at x 20-29
// (rows 5-14), mapped for red.
cv::Mat TwoBlocks() {
  cv::Mat rgb(20, 40, CV_8UC3, cv::Scalar(110, 120, 125));
  rgb(cv::Rect(0, 5, 10, 10)).setTo(cv::Scalar(200, 40, 40));
  rgb(cv::Rect(20, 5, 10, 10)).setTo(cv::Scalar(30, 85, 170));
  return rgb;
}

TEST(MapColor, MarksThePixelsOfOneColour) {
  const ColorMap m = MapColor(TwoBlocks(), ColorName::kRed, 1, 1);
  ASSERT_EQ(m.width, 40);
  ASSERT_EQ(m.height, 20);
  int red = 0;
  for (uint8_t h : m.hits) red += h;
  EXPECT_EQ(red, 100);
  EXPECT_EQ(m.hits[7 * 40 + 3], 1);
  EXPECT_EQ(m.hits[7 * 40 + 23], 0);
  EXPECT_TRUE(MapColor(TwoBlocks(), ColorName::kNone, 1, 1).empty());
}

TEST(ObjectShares, TheBoxLessItsRing) {
  // Frame pixels are twice the map's: scale 0.5.
  const ColorMap m = MapColor(TwoBlocks(), ColorName::kRed, 0.5, 0.5);
  const std::vector<ColorAnswer> targets = {
      {0.9f, {0, 10, 20, 30}},       // exactly the red block: all red, its ring has some
      {0.8f, {40, 10, 60, 30}},      // the blue block
      {0.5f, {200, 200, 260, 260}},  // outside the frame
  };
  const std::vector<double> s = ObjectShares(m, targets);
  ASSERT_EQ(s.size(), 3u);
  // Ring: x -7..17 clamped 0..17, y -2..22 clamped 0..20 (340 px, 100 red ones inside the
  // box): 0 red pixels outside the box.
  EXPECT_DOUBLE_EQ(s[0], 1.0);
  EXPECT_DOUBLE_EQ(s[1], 0.0);
  EXPECT_DOUBLE_EQ(s[2], 0.0);
  // A box inside a large red region holds no more red than its surroundings.
  cv::Mat all_red(20, 40, CV_8UC3, cv::Scalar(200, 40, 40));
  EXPECT_DOUBLE_EQ(ObjectShares(MapColor(all_red, ColorName::kRed, 1, 1),
                                std::vector<ColorAnswer>{{0.9f, {15, 5, 25, 15}}})[0],
                   0.0);
}

TEST(CheckColors, LowersTheBoxesOfAnotherColour) {
  const ColorCheckParams p;
  const ColorMap m = MapColor(TwoBlocks(), ColorName::kRed, 1, 1);
  const std::vector<ColorAnswer> targets = {
      {0.9f, {20, 5, 30, 15}},   // blue: lowered
      {0.5f, {0, 5, 10, 15}},    // red: the best share
      {0.05f, {2, 6, 8, 14}},    // red too, not a candidate: kept
      {0.04f, {32, 2, 38, 18}},  // water, not a candidate: lowered all the same
  };
  const std::vector<ColorVerdict> v = CheckColors(m, targets);
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[0].factor, p.mismatch_factor);
  EXPECT_TRUE(v[0].mismatch);
  EXPECT_EQ(v[1].factor, 1);
  EXPECT_EQ(v[2].factor, 1);
  EXPECT_EQ(v[3].factor, p.mismatch_factor);
  EXPECT_FALSE(v[0].outside_order);
  // The only red box is no candidate: no candidate reaches min_share, nothing changes.
  const std::vector<ColorVerdict> none =
      CheckColors(m, std::vector<ColorAnswer>{{0.9f, {20, 5, 30, 15}}, {0.01f, {0, 5, 10, 15}}});
  EXPECT_EQ(none[0].factor, 1);
  EXPECT_EQ(none[1].factor, 1);
  // A dark frame: black everywhere, nothing named red; and an empty map.
  cv::Mat night(20, 40, CV_8UC3, cv::Scalar(10, 10, 12));
  for (const ColorVerdict& x : CheckColors(MapColor(night, ColorName::kRed, 1, 1), targets))
    EXPECT_EQ(x.factor, 1);
  EXPECT_EQ(CheckColors(ColorMap{}, targets).size(), 4u);
  EXPECT_TRUE(CheckColors(m, {}).empty());
}

}  // namespace
}  // namespace potamoi::engine::post
