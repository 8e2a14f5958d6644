#include "tools/synth/query_eval.h"

#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace potamoi::synth {
namespace {

using data::Category;
using data::Motion;
using data::Superlative;
using ::testing::ElementsAre;

data::SceneObject Obj(int id, Category c, const char* color, float d, Motion m, float x,
                      bool visible = true) {
  data::SceneObject o;
  o.instance = id;
  o.category = c;
  o.color = color;
  o.distance_m = d;
  o.motion = m;
  o.speed_mps = m == Motion::kStationary ? 0.f : 2.f;
  o.box = {x, 10, x + 10, 20};
  o.visible = visible;
  return o;
}

std::vector<data::SceneObject> Scene() {
  return {Obj(1, Category::kBoat, "red", 20, Motion::kApproaching, 100),
          Obj(2, Category::kBoat, "red", 40, Motion::kMovingAway, 50),
          Obj(3, Category::kBoat, "red", 20, Motion::kApproaching, 300),
          Obj(4, Category::kBuoy, "yellow", 10, Motion::kStationary, 10),
          Obj(5, Category::kBoat, "red", 5, Motion::kApproaching, 0, /*visible=*/false)};
}

TEST(EvaluateQuery, FiltersSkipInvisibleObjects) {
  data::Query q;
  q.category = Category::kBoat;
  EXPECT_THAT(EvaluateQuery(q, Scene()), ElementsAre(1, 2, 3));
}

TEST(EvaluateQuery, DistanceBoundsAreMaxInclusiveMinExclusive) {
  data::Query q;
  q.max_distance_m = 20;
  EXPECT_THAT(EvaluateQuery(q, Scene()), ElementsAre(1, 3, 4));
  data::Query r;
  r.min_distance_m = 20;
  EXPECT_THAT(EvaluateQuery(r, Scene()), ElementsAre(2));
}

TEST(EvaluateQuery, NearestTiesGoToLowerInstance) {
  data::Query q;
  q.category = Category::kBoat;
  q.superlative = Superlative::kNearest;
  q.count = 1;
  EXPECT_THAT(EvaluateQuery(q, Scene()), ElementsAre(1));
  q.count = 0;  // superlative without count means one
  EXPECT_THAT(EvaluateQuery(q, Scene()), ElementsAre(1));
}

TEST(EvaluateQuery, CountWithSuperlative) {
  data::Query q;
  q.category = Category::kBoat;
  q.superlative = Superlative::kLeftmost;
  q.count = 2;
  EXPECT_THAT(EvaluateQuery(q, Scene()), ElementsAre(1, 2));
  q.superlative = Superlative::kFarthest;
  EXPECT_THAT(EvaluateQuery(q, Scene()), ElementsAre(1, 2));
}

TEST(IsRadarOnly, LookAlikesNeedRadar) {
  data::Query q;
  q.category = Category::kBoat;
  q.color = "red";
  q.motion = Motion::kApproaching;
  EXPECT_TRUE(IsRadarOnly(q, Scene()));  // boat 2 is red too, moving away
  data::Query v;
  v.category = Category::kBuoy;
  EXPECT_FALSE(IsRadarOnly(v, Scene()));
}

}  // namespace
}  // namespace potamoi::synth
