// engine/post/radar_check: what a prompt's radar constraints parse to, and which targets'
// radar answers contradict them.
#include "engine/post/radar_check.h"

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "nlohmann/json.hpp"

namespace potamoi::engine::post {
namespace {

// The phrase table both implementations are held to (the C++ here, the Python mirror in
// tools/reference/tests/test_radar_check.py): tests/engine/radar_check_phrases.json.
nlohmann::json Phrases() {
  const char* path = std::getenv("POTAMOI_RADAR_CHECK_PHRASES");
  std::ifstream in(path != nullptr ? path : "");
  EXPECT_TRUE(in.good()) << "POTAMOI_RADAR_CHECK_PHRASES: cannot read the phrase table";
  return in.good() ? nlohmann::json::parse(in)["cases"] : nlohmann::json::array();
}

MotionConstraint MotionNamed(const std::string& name) {
  if (name == "approaching") return MotionConstraint::kApproaching;
  if (name == "moving_away") return MotionConstraint::kMovingAway;
  if (name == "stationary") return MotionConstraint::kStationary;
  ADD_FAILURE() << "unknown motion " << name;
  return MotionConstraint::kNone;
}

TEST(ParseRadarConstraints, ThePhraseTable) {
  const nlohmann::json cases = Phrases();
  ASSERT_GE(cases.size(), 31u);
  for (const nlohmann::json& e : cases) {
    const std::string prompt = e["prompt"];
    const RadarConstraints c = ParseRadarConstraints(prompt);
    EXPECT_FLOAT_EQ(c.max_range_m, e.value("max_range_m", -1.0f)) << prompt;
    EXPECT_FLOAT_EQ(c.min_range_m, e.value("min_range_m", -1.0f)) << prompt;
    EXPECT_EQ(c.motion, e.contains("motion") ? MotionNamed(e["motion"]) : MotionConstraint::kNone)
        << prompt;
    const std::string order = e.value("order", "");
    EXPECT_EQ(c.order, order == "nearest"    ? RangeOrder::kNearest
                       : order == "farthest" ? RangeOrder::kFarthest
                                             : RangeOrder::kNone)
        << prompt;
    EXPECT_EQ(c.order_count, e.value("order_count", 1)) << prompt;
    const bool names_something = e.size() > 1;
    EXPECT_EQ(c.empty(), !names_something) << prompt;
  }
}

TEST(ParseRadarConstraints, AnyTextIsSafe) {
  EXPECT_TRUE(ParseRadarConstraints("").empty());
  EXPECT_TRUE(ParseRadarConstraints(" ..//--  \t\n").empty());
  EXPECT_TRUE(ParseRadarConstraints("within").empty());
  EXPECT_TRUE(ParseRadarConstraints("between 20 and").empty());
  EXPECT_TRUE(ParseRadarConstraints("within " + std::string(5000, '9') + " m").empty());
  EXPECT_TRUE(ParseRadarConstraints("\xc3\xa0 l'\xc3\xa9"
                                    "cart, \xe2\x80\x9c"
                                    "statique\xe2\x80\x9d")
                  .empty());
}

TEST(RadarCheckFactors, ContradictingRangeOrMotionIsPenalised) {
  const RadarConstraints c = ParseRadarConstraints("the boats within 30 meters approaching us");
  const std::vector<RadarAnswer> targets = {
      {0.9f, 3, 20, -1.0f},  // passes
      {0.8f, 3, 45, -1.0f},  // too far
      {0.7f, 2, 25, 0.1f},   // not approaching
      {0.6f, 0, 99, 5.0f},   // no radar answer: left alone
      {0.5f, 1, 30, -0.3f},  // on both limits: passes
  };
  std::vector<bool> mismatch;
  const RadarCheckParams p;
  const std::vector<float> f = RadarCheckFactors(c, targets, p, &mismatch);
  EXPECT_EQ(f, (std::vector<float>{1, p.mismatch_factor, p.mismatch_factor, 1, 1}));
  EXPECT_EQ(mismatch, (std::vector<bool>{false, true, true, false, false}));
}

TEST(RadarCheckFactors, StationaryAndMovingAway) {
  const RadarCheckParams p;
  const std::vector<RadarAnswer> targets = {{0.9f, 2, 10, 0.05f}, {0.8f, 2, 10, 1.2f}};
  EXPECT_EQ(RadarCheckFactors(ParseRadarConstraints("the stationary buoy"), targets),
            (std::vector<float>{1, p.mismatch_factor}));
  EXPECT_EQ(RadarCheckFactors(ParseRadarConstraints("the boat moving away"), targets),
            (std::vector<float>{p.mismatch_factor, 1}));
}

TEST(RadarCheckFactors, OrderKeepsTheNearestCandidates) {
  const RadarCheckParams p;
  const std::vector<RadarAnswer> targets = {
      {0.9f, 3, 40, 0},  // candidate, third nearest
      {0.8f, 3, 12, 0},  // candidate, nearest
      {0.5f, 0, 1, 0},   // no radar: not a candidate
      {0.4f, 3, 20, 0},  // candidate, second nearest
      {0.05f, 3, 2, 0},  // below 0.1 x the best score: not a candidate
  };
  EXPECT_EQ(RadarCheckFactors(ParseRadarConstraints("the two nearest boats"), targets),
            (std::vector<float>{p.order_factor, 1, 1, 1, 1}));
  EXPECT_EQ(RadarCheckFactors(ParseRadarConstraints("the farthest boat"), targets),
            (std::vector<float>{1, p.order_factor, 1, p.order_factor, 1}));
  EXPECT_EQ(RadarCheckFactors(ParseRadarConstraints("the five nearest boats"), targets),
            (std::vector<float>(5, 1.0f)));
  // A target out of range is no candidate for the order.
  EXPECT_EQ(RadarCheckFactors(ParseRadarConstraints("the nearest boat farther than 15 m"), targets),
            (std::vector<float>{p.order_factor, p.mismatch_factor, 1, 1, p.mismatch_factor}));
  EXPECT_TRUE(RadarCheckFactors(ParseRadarConstraints("the nearest boat"), {}).empty());
}

}  // namespace
}  // namespace potamoi::engine::post
