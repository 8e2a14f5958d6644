// engine/post/radar_check: what a prompt's radar constraints parse to, and which targets'
// radar answers contradict them.
#include "engine/post/radar_check.h"

#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/engine/check_tables.h"

namespace potamoi::engine::post {
namespace {

// The tables both implementations are held to (the C++ here, the Python mirror in
// tools/reference/tests/test_radar_check.py): the phrases, written by hand
// (tests/engine/radar_check_phrases.json), and a soup of their words, generated from the
// Python mirror's parse (radar_check_soup.json, make_prompt_check_soups.py).
using testing::CheckTable;

MotionConstraint MotionNamed(const std::string& name) {
  if (name == "approaching") return MotionConstraint::kApproaching;
  if (name == "moving_away") return MotionConstraint::kMovingAway;
  if (name == "stationary") return MotionConstraint::kStationary;
  if (name == "crossing") return MotionConstraint::kCrossing;
  ADD_FAILURE() << "unknown motion " << name;
  return MotionConstraint::kNone;
}

void ExpectTable(const nlohmann::json& cases) {
  for (const nlohmann::json& e : cases) {
    const std::string prompt = e["prompt"];
    const RadarConstraints c = ParseRadarConstraints(prompt);
    EXPECT_FLOAT_EQ(c.max_range_m, e.value("max_range_m", -1.0f)) << prompt;
    EXPECT_FLOAT_EQ(c.min_range_m, e.value("min_range_m", -1.0f)) << prompt;
    EXPECT_FLOAT_EQ(c.min_speed_mps, e.value("min_speed_mps", -1.0f)) << prompt;
    EXPECT_EQ(c.motion, e.contains("motion") ? MotionNamed(e["motion"]) : MotionConstraint::kNone)
        << prompt;
    const std::string order = e.value("order", "");
    EXPECT_EQ(c.order, order == "nearest"    ? RangeOrder::kNearest
                       : order == "farthest" ? RangeOrder::kFarthest
                       : order == "fastest"  ? RangeOrder::kFastest
                                             : RangeOrder::kNone)
        << prompt;
    EXPECT_EQ(c.order_count, e.value("order_count", 1)) << prompt;
    const bool names_something = e.size() > 1;
    EXPECT_EQ(c.empty(), !names_something) << prompt;
  }
}

TEST(ParseRadarConstraints, ThePhraseTable) {
  const nlohmann::json cases = CheckTable("POTAMOI_RADAR_CHECK_PHRASES");
  ASSERT_GE(cases.size(), 31u);
  ExpectTable(cases);
}

TEST(ParseRadarConstraints, TheWordSoupParsesAsInPython) {
  const nlohmann::json cases = CheckTable("POTAMOI_RADAR_CHECK_SOUP");
  ASSERT_GE(cases.size(), 100u);
  ExpectTable(cases);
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

// The verdicts' factors, mismatch and outside-order flags, each as one vector.
struct Verdicts {
  std::vector<float> factor;
  std::vector<bool> mismatch, outside_order;
};

Verdicts Check(const char* prompt, const std::vector<RadarAnswer>& targets) {
  Verdicts out;
  for (const RadarVerdict& v : CheckRadarAnswers(ParseRadarConstraints(prompt), targets)) {
    out.factor.push_back(v.factor);
    out.mismatch.push_back(v.mismatch);
    out.outside_order.push_back(v.outside_order);
  }
  return out;
}

TEST(CheckRadarAnswers, ContradictingRangeOrMotionIsPenalised) {
  const RadarCheckParams p;
  const Verdicts v = Check("the boats within 30 meters approaching us",
                           {
                               {0.9f, 3, 20, -1.0f},  // passes
                               {0.8f, 3, 45, -1.0f},  // too far
                               {0.7f, 2, 25, 0.1f},   // not approaching
                               {0.6f, 0, 99, 5.0f},   // no radar answer: left alone
                               {0.5f, 1, 30, -0.3f},  // on both limits: passes
                           });
  EXPECT_EQ(v.factor, (std::vector<float>{1, p.mismatch_factor, p.mismatch_factor, 1, 1}));
  EXPECT_EQ(v.mismatch, (std::vector<bool>{false, true, true, false, false}));
  EXPECT_EQ(v.outside_order, std::vector<bool>(5, false));
}

TEST(CheckRadarAnswers, StationaryAndMovingAway) {
  const RadarCheckParams p;
  const std::vector<RadarAnswer> targets = {{0.9f, 2, 10, 0.05f}, {0.8f, 2, 10, 1.2f}};
  EXPECT_EQ(Check("the stationary buoy", targets).factor,
            (std::vector<float>{1, p.mismatch_factor}));
  EXPECT_EQ(Check("the boat moving away", targets).factor,
            (std::vector<float>{p.mismatch_factor, 1}));
}

// One radial velocity bounds the speed from below: under a speed a radially still target
// is likely stationary (the milder slow factor), one moving fast along the beam is not
// crossing, and "the fastest" orders by |v|.
TEST(CheckRadarAnswers, SpeedCrossingAndFastest) {
  const RadarCheckParams p;
  const std::vector<RadarAnswer> targets = {
      {0.9f, 3, 40, 0.1f},   // radially still
      {0.8f, 3, 30, -2.5f},  // approaching fast
      {0.7f, 3, 20, 0.6f},   // slowly along the beam: a speed bound cannot tell
      {0.6f, 0, 0, 0},       // no radar answer
  };
  const Verdicts faster = Check("the boat faster than 2 m/s", targets);
  EXPECT_EQ(faster.factor, (std::vector<float>{p.slow_factor, 1, 1, 1}));
  EXPECT_EQ(faster.mismatch, (std::vector<bool>{true, false, false, false}));
  EXPECT_EQ(Check("the boat crossing our path", targets).factor,
            (std::vector<float>{1, p.mismatch_factor, 1, 1}));
  const Verdicts fastest = Check("the fastest boat", targets);
  EXPECT_EQ(fastest.factor, (std::vector<float>{p.slow_factor, 1, p.order_factor, 1}));
  EXPECT_EQ(fastest.outside_order, (std::vector<bool>{false, false, true, false}));
  EXPECT_EQ(Check("the two fastest boats", targets).factor,
            (std::vector<float>{p.slow_factor, 1, 1, 1}));
}

TEST(CheckRadarAnswers, OrderKeepsTheNearestCandidates) {
  const RadarCheckParams p;
  const std::vector<RadarAnswer> targets = {
      {0.9f, 3, 40, 0},  // candidate, third nearest
      {0.8f, 3, 12, 0},  // candidate, nearest
      {0.5f, 0, 1, 0},   // no radar: not a candidate
      {0.4f, 3, 20, 0},  // candidate, second nearest
      {0.05f, 3, 2, 0},  // below 0.1 x the best score: not a candidate
  };
  const Verdicts two = Check("the two nearest boats", targets);
  EXPECT_EQ(two.factor, (std::vector<float>{p.order_factor, 1, 1, 1, 1}));
  EXPECT_EQ(two.outside_order, (std::vector<bool>{true, false, false, false, false}));
  EXPECT_EQ(two.mismatch, std::vector<bool>(5, false));
  EXPECT_EQ(Check("the farthest boat", targets).factor,
            (std::vector<float>{1, p.order_factor, 1, p.order_factor, 1}));
  EXPECT_EQ(Check("the five nearest boats", targets).factor, (std::vector<float>(5, 1.0f)));
  // A target out of range is no candidate for the order.
  const Verdicts bounded = Check("the nearest boat farther than 15 m", targets);
  EXPECT_EQ(bounded.factor,
            (std::vector<float>{p.order_factor, p.mismatch_factor, 1, 1, p.mismatch_factor}));
  EXPECT_EQ(bounded.outside_order, (std::vector<bool>{true, false, false, false, false}));
  EXPECT_EQ(bounded.mismatch, (std::vector<bool>{false, true, false, false, true}));
  EXPECT_TRUE(CheckRadarAnswers(ParseRadarConstraints("the nearest boat"), {}).empty());
}

}  // namespace
}  // namespace potamoi::engine::post
