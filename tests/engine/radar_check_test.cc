// engine/post/radar_check: what a prompt's radar constraints parse to, and which targets'
// radar answers contradict them.
#include "engine/post/radar_check.h"

#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace potamoi::engine::post {
namespace {

struct Expected {
  const char* prompt;
  float max_range_m = -1, min_range_m = -1;
  MotionConstraint motion = MotionConstraint::kNone;
  RangeOrder order = RangeOrder::kNone;
  int order_count = 1;
};

void ExpectParse(const Expected& e) {
  const RadarConstraints c = ParseRadarConstraints(e.prompt);
  EXPECT_FLOAT_EQ(c.max_range_m, e.max_range_m) << e.prompt;
  EXPECT_FLOAT_EQ(c.min_range_m, e.min_range_m) << e.prompt;
  EXPECT_EQ(c.motion, e.motion) << e.prompt;
  EXPECT_EQ(c.order, e.order) << e.prompt;
  EXPECT_EQ(c.order_count, e.order_count) << e.prompt;
}

constexpr auto kApproaching = MotionConstraint::kApproaching;
constexpr auto kAway = MotionConstraint::kMovingAway;
constexpr auto kStationary = MotionConstraint::kStationary;
constexpr auto kNearest = RangeOrder::kNearest;
constexpr auto kFarthest = RangeOrder::kFarthest;

// Every distance, motion and order phrasing of tools/synth/prompt_grammar.cc.
TEST(ParseRadarConstraints, TheSyntheticGrammarsPhrasings) {
  const std::vector<Expected> cases = {
      {"find the boat within 30 meters", 30},
      {"the kayaks within 12.5 m on the left", 12.5f},
      {"which buoy is less than 40 meters away?", 40},
      {"the pier closer than 20 m", 20},
      {"the columns no more than 100 meters from us we can see", 100},
      {"the piece of rubbish farther than 10 m in the right part of the view.", -1, 10},
      {"all ships more than 50 meters away", -1, 50},
      {"the boat beyond 60 meters", -1, 60},
      {"the buoys over 70 m from us", -1, 70},
      {"the canoes between 20 and 40 meters away", 40, 20},
      {"the ships 30 to 60 m away from us", 60, 30},
      {"the red boat approaching us", -1, -1, kApproaching},
      {"the boat coming toward us", -1, -1, kApproaching},
      {"the boat heading toward us", -1, -1, kApproaching},
      {"the kayak moving closer to us", -1, -1, kApproaching},
      {"the ship heading our way!", -1, -1, kApproaching},
      {"the boat moving away from us", -1, -1, kAway},
      {"the boat heading away from us", -1, -1, kAway},
      {"the ship sailing away from us", -1, -1, kAway},
      {"the canoe going away from us", -1, -1, kAway},
      {"the buoy that is stationary", -1, -1, kStationary},
      {"the boat which is not moving", -1, -1, kStationary},
      {"the boats standing still", -1, -1, kStationary},
      {"the ship at rest", -1, -1, kStationary},
      {"the static kayak", -1, -1, kStationary},
      {"the nearest boat", -1, -1, MotionConstraint::kNone, kNearest},
      {"the closest buoy", -1, -1, MotionConstraint::kNone, kNearest},
      {"the farthest ship", -1, -1, MotionConstraint::kNone, kFarthest},
      {"Wow, look at the seven nearest pillars!", -1, -1, MotionConstraint::kNone, kNearest, 7},
      {"where are the six most distant orange buoys?", -1, -1, MotionConstraint::kNone, kFarthest,
       6},
      {"the two nearest boats approaching us within 30 meters", 30, -1, kApproaching, kNearest, 2},
  };
  for (const Expected& e : cases) ExpectParse(e);
}

TEST(ParseRadarConstraints, NegationsUnitsAndCase) {
  ExpectParse({"the boat no less than 30 m from us", -1, 30});
  ExpectParse({"the boat no closer than 30 m", -1, 30});
  ExpectParse({"the ships at least 25 meters away", -1, 25});
  ExpectParse({"the ships at most 25 metres away", 25});
  ExpectParse({"the ship within 0.5 km", 500});
  ExpectParse({"the boat within 30m", 30});
  ExpectParse({"THE BOAT WITHIN 30 METERS, APPROACHING US", 30, -1, kApproaching});
  // "not moving" is the motion; "closer than 60 m" the bound (the generator writes this).
  ExpectParse({"find the large orange buoy in the center which is not moving closer than 60 m", 60,
               -1, kStationary});
  ExpectParse({"the boat that is not approaching us"});
  ExpectParse({"the boats approaching us or moving away from us"});  // no single motion
}

// What one radar frame cannot check, or what is not about our range, parses to nothing.
TEST(ParseRadarConstraints, WhatTheRadarCannotCheckIsLeftAlone) {
  for (const char* prompt : {
           "the boat faster than 2 m/s",
           "the kayak moving faster than 3 meters per second",
           "the ship going more than 4 m/s",
           "the boat at a speed above 1.5 m/s",
           "the boat crossing in front of us",
           "the fastest boat",
           "the boat nearest to the bridge",
           "the buoy closest to the pier",
           "the boat approaching the bridge",
           "the 2 red boats",
           "the boat 30 meters away",
           "the red buoy on the left",
       }) {
    EXPECT_TRUE(ParseRadarConstraints(prompt).empty()) << prompt;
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
  ExpectParse({"within 1.5.5 m", -1});  // "1.5", then "5 m" with no bound before it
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
