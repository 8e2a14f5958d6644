#include <string_view>

#include "data/sample.h"
#include "gtest/gtest.h"

namespace potamoi::data {
namespace {

template <typename Enum>
void ExpectRoundTrip(int n) {
  for (int i = 0; i < n; ++i) {
    const Enum e = static_cast<Enum>(i);
    const std::optional<Enum> back = Parse<Enum>(Name(e));
    ASSERT_TRUE(back.has_value()) << Name(e);
    EXPECT_EQ(*back, e) << Name(e);
  }
  EXPECT_FALSE(Parse<Enum>("").has_value());
  EXPECT_FALSE(Parse<Enum>("no_such_name").has_value());
}

TEST(Enums, NamesAsDocumented) {
  EXPECT_EQ(Name(Category::kPier), "pier");
  EXPECT_EQ(Name(Category::kPleasureBoat), "pleasure_boat");
  EXPECT_EQ(Name(Category::kRubbish), "rubbish");
  EXPECT_EQ(Name(SentencePattern::kStatementEgocentric), "statement_egocentric");
  EXPECT_EQ(Name(SentencePattern::kExclamation), "exclamation");
  EXPECT_EQ(Name(QueryType::kPartialFeatures), "partial_features");
  EXPECT_EQ(Name(Waterway::kMoat), "moat");
  EXPECT_EQ(Name(Lighting::kFog), "fog");
  EXPECT_EQ(Name(Split::kVal), "val");
  EXPECT_EQ(Name(SizeClass::kLarge), "large");
  EXPECT_EQ(Name(Motion::kMovingAway), "moving_away");
  EXPECT_EQ(Name(ImageRegion::kCenter), "center");
  EXPECT_EQ(Name(Superlative::kNone), "none");
  EXPECT_EQ(Name(Superlative::kRightmost), "rightmost");
}

TEST(Enums, CategoryIndexIsWaterScenesLabel) {
  EXPECT_EQ(static_cast<int>(Category::kShip), 3);
  EXPECT_EQ(static_cast<int>(Category::kKayak), 6);
  EXPECT_EQ(static_cast<int>(Category::kRubbish), kNumCategories - 1);
}

TEST(Enums, ParseInvertsNameForEveryValue) {
  ExpectRoundTrip<Category>(8);
  ExpectRoundTrip<SentencePattern>(4);
  ExpectRoundTrip<QueryType>(4);
  ExpectRoundTrip<Waterway>(4);
  ExpectRoundTrip<Lighting>(4);
  ExpectRoundTrip<Split>(3);
  ExpectRoundTrip<SizeClass>(3);
  ExpectRoundTrip<Motion>(4);
  ExpectRoundTrip<ImageRegion>(3);
  ExpectRoundTrip<Superlative>(6);
}

TEST(Enums, ParseIsCaseSensitive) { EXPECT_FALSE(Parse<Category>("Boat").has_value()); }

}  // namespace
}  // namespace potamoi::data
