// engine/post/count_check: how many targets a prompt names, and which targets fall after
// them.
#include "engine/post/count_check.h"

#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/engine/check_tables.h"

namespace potamoi::engine::post {
namespace {

// The table both implementations are held to (the Python mirror's test is
// tools/reference/tests/test_count_check.py), written by hand.
TEST(ParseTargetCount, ThePhraseTable) {
  const nlohmann::json cases = testing::CheckTable("POTAMOI_COUNT_CHECK_PHRASES");
  ASSERT_GE(cases.size(), 20u);
  for (const nlohmann::json& e : cases) {
    const std::string prompt = e["prompt"];
    EXPECT_EQ(ParseTargetCount(prompt), e["count"].get<int>()) << prompt;
  }
}

TEST(ParseTargetCount, AnyTextIsSafe) {
  EXPECT_EQ(ParseTargetCount(" ..//--  \t\n"), 0);
  EXPECT_EQ(ParseTargetCount("le bateau \xc3\xa0 gauche"), 0);
  EXPECT_EQ(ParseTargetCount(std::string(5000, '9') + " boats"), 0);
  EXPECT_EQ(ParseTargetCount("1000 boats"), 0);  // beyond 100: no count, and plural
  EXPECT_EQ(ParseTargetCount("boat"), 1);
}

TEST(CheckCount, LowersTheTargetsAfterTheCountBest) {
  const CountCheckParams p;
  const std::vector<float> scores = {0.3f, 0.9f, 0.5f, 0.5f, 0.1f};
  const std::vector<CountVerdict> two = CheckCount(2, scores);
  // The best is 0.9, then the first of the two 0.5s: the rest get the factor.
  const std::vector<float> factors = {p.beyond_factor, 1, 1, p.beyond_factor, p.beyond_factor};
  ASSERT_EQ(two.size(), scores.size());
  for (size_t i = 0; i < scores.size(); ++i) {
    EXPECT_EQ(two[i].factor, factors[i]) << i;
    EXPECT_EQ(two[i].outside_order, factors[i] < 1) << i;
    EXPECT_FALSE(two[i].mismatch) << i;
  }
  for (int count : {0, 5, 6})
    for (const CountVerdict& v : CheckCount(count, scores)) EXPECT_EQ(v.factor, 1) << count;
  EXPECT_EQ(CheckCount(1, scores, {.beyond_factor = 0.25f})[0].factor, 0.25f);
  EXPECT_TRUE(CheckCount(1, {}).empty());
}

}  // namespace
}  // namespace potamoi::engine::post
