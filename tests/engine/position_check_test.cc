// engine/post/position_check: what a prompt's image positions parse to, and which
// targets' boxes contradict them.
#include "engine/post/position_check.h"

#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/engine/check_tables.h"

namespace potamoi::engine::post {
namespace {

// The tables both implementations are held to (the Python mirror's test is
// tools/reference/tests/test_position_check.py): the phrases, written by hand
// (position_check_phrases.json), and a soup of their words, generated from the mirror's
// parse (position_check_soup.json, make_prompt_check_soups.py).
using testing::CheckTable;

ImageSide SideNamed(const std::string& name) {
  if (name == "left") return ImageSide::kLeft;
  if (name == "center") return ImageSide::kCenter;
  if (name == "right") return ImageSide::kRight;
  ADD_FAILURE() << "unknown side " << name;
  return ImageSide::kNone;
}

void ExpectTable(const nlohmann::json& cases) {
  for (const nlohmann::json& e : cases) {
    const std::string prompt = e["prompt"];
    const PositionConstraints c = ParsePositionConstraints(prompt);
    EXPECT_EQ(c.side, e.contains("side") ? SideNamed(e["side"]) : ImageSide::kNone) << prompt;
    const std::string order = e.value("order", "");
    EXPECT_EQ(c.order, order == "leftmost"    ? SideOrder::kLeftmost
                       : order == "rightmost" ? SideOrder::kRightmost
                                              : SideOrder::kNone)
        << prompt;
    EXPECT_EQ(c.order_count, e.value("order_count", 1)) << prompt;
    EXPECT_EQ(c.empty(), e.size() == 1) << prompt;
  }
}

TEST(ParsePositionConstraints, ThePhraseTable) {
  const nlohmann::json cases = CheckTable("POTAMOI_POSITION_CHECK_PHRASES");
  ASSERT_GE(cases.size(), 20u);
  ExpectTable(cases);
}

TEST(ParsePositionConstraints, TheWordSoupParsesAsInPython) {
  const nlohmann::json cases = CheckTable("POTAMOI_POSITION_CHECK_SOUP");
  ASSERT_GE(cases.size(), 100u);
  ExpectTable(cases);
}

TEST(ParsePositionConstraints, AnyTextIsSafe) {
  EXPECT_TRUE(ParsePositionConstraints("").empty());
  EXPECT_TRUE(ParsePositionConstraints("on the").empty());
  EXPECT_TRUE(ParsePositionConstraints(" ..//--  \t\n").empty());
  EXPECT_TRUE(ParsePositionConstraints("\xc3\xa0 gauche, \xe2\x80\x9c\xe2\x80\x9d").empty());
  EXPECT_EQ(ParsePositionConstraints("on the left of").side, ImageSide::kNone);
  EXPECT_EQ(ParsePositionConstraints(std::string(5000, '9') + " leftmost").order_count, 1);
}

TEST(SideOf, ThirdsOfTheFrame) {
  EXPECT_EQ(SideOf(0, 640), ImageSide::kLeft);
  EXPECT_EQ(SideOf(213.3f, 640), ImageSide::kLeft);
  EXPECT_EQ(SideOf(213.4f, 640), ImageSide::kCenter);
  EXPECT_EQ(SideOf(426.6f, 640), ImageSide::kCenter);
  EXPECT_EQ(SideOf(426.7f, 640), ImageSide::kRight);
  EXPECT_EQ(SideOf(640, 640), ImageSide::kRight);
}

struct Verdicts {
  std::vector<float> factor;
  std::vector<bool> mismatch, outside_order;
};

Verdicts Check(const char* prompt, const std::vector<PositionAnswer>& targets) {
  Verdicts out;
  for (const PositionVerdict& v : CheckPositions(ParsePositionConstraints(prompt), targets, 600)) {
    out.factor.push_back(v.factor);
    out.mismatch.push_back(v.mismatch);
    out.outside_order.push_back(v.outside_order);
  }
  return out;
}

TEST(CheckPositions, BoxesOutsideTheThirdArePenalised) {
  const PositionCheckParams p;
  const std::vector<PositionAnswer> targets = {
      {0.9f, 10, 60},    // centre 35: left
      {0.8f, 150, 270},  // centre 210: centre (a box reaching into the left third)
      {0.7f, 450, 560},  // right
      {0.6f, 180, 210},  // centre 195: left, just
  };
  const Verdicts left = Check("the boats on the left", targets);
  EXPECT_EQ(left.factor, (std::vector<float>{1, p.mismatch_factor, p.mismatch_factor, 1}));
  EXPECT_EQ(left.mismatch, (std::vector<bool>{false, true, true, false}));
  EXPECT_EQ(left.outside_order, std::vector<bool>(4, false));
  EXPECT_EQ(Check("the boat in the middle", targets).factor,
            (std::vector<float>{p.mismatch_factor, 1, p.mismatch_factor, p.mismatch_factor}));
  EXPECT_EQ(Check("the ship on the right", targets).factor,
            (std::vector<float>{p.mismatch_factor, p.mismatch_factor, 1, p.mismatch_factor}));
  EXPECT_EQ(Check("the boat to the left of the bridge", targets).factor,
            std::vector<float>(4, 1.0f));
}

TEST(CheckPositions, OrderKeepsTheLeftmostCandidates) {
  const PositionCheckParams p;
  const std::vector<PositionAnswer> targets = {
      {0.9f, 300, 340},  // candidate, third from the left
      {0.8f, 100, 120},  // candidate, leftmost
      {0.4f, 200, 220},  // candidate, second
      {0.05f, 0, 10},    // below 0.1 x the best score: not a candidate
  };
  const Verdicts two = Check("the two leftmost boats", targets);
  EXPECT_EQ(two.factor, (std::vector<float>{p.order_factor, 1, 1, 1}));
  EXPECT_EQ(two.outside_order, (std::vector<bool>{true, false, false, false}));
  EXPECT_EQ(Check("the rightmost boat", targets).factor,
            (std::vector<float>{1, p.order_factor, p.order_factor, 1}));
  // A box outside the named third is no candidate: "the leftmost boat on the right".
  const Verdicts bounded = Check("the leftmost boat on the right",
                                 {{0.9f, 500, 520}, {0.8f, 100, 140}, {0.5f, 420, 440}});
  EXPECT_EQ(bounded.factor, (std::vector<float>{p.order_factor, p.mismatch_factor, 1}));
  EXPECT_EQ(bounded.mismatch, (std::vector<bool>{false, true, false}));
  EXPECT_TRUE(CheckPositions(ParsePositionConstraints("the leftmost boat"), {}, 640).empty());
}

}  // namespace
}  // namespace potamoi::engine::post
