#include "tools/synth/generator.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "gtest/gtest.h"
#include "opencv2/core.hpp"
#include "tools/synth/prompt_grammar.h"
#include "tools/synth/query_eval.h"

namespace potamoi::synth {
namespace {

SynthOptions SmallOptions() {
  SynthOptions o;
  o.seed = 11;
  o.width = 640;
  o.height = 360;
  o.num_samples = 0;
  return o;
}

TEST(GenerateScene, SameIndexSameScene) {
  const SynthOptions o = SmallOptions();
  for (uint64_t i : {0u, 5u, 17u}) {
    const Scene a = GenerateScene(o, i), b = GenerateScene(o, i);
    ASSERT_EQ(a.image.size(), b.image.size());
    EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0) << "index " << i;
    EXPECT_EQ(a.radar, b.radar) << "index " << i;
    EXPECT_EQ(a.annotation, b.annotation) << "index " << i;
  }
  EXPECT_NE(GenerateScene(o, 1).annotation.prompt + GenerateScene(o, 2).annotation.prompt,
            GenerateScene(o, 1).annotation.prompt + GenerateScene(o, 1).annotation.prompt);
}

TEST(GenerateScene, ImageAndCalibrationMatchOptions) {
  SynthOptions o = SmallOptions();
  const Scene s = GenerateScene(o, 3);
  EXPECT_EQ(s.image.type(), CV_8UC3);
  EXPECT_EQ(s.image.cols, 640);
  EXPECT_EQ(s.image.rows, 360);
  // fx scales with the width: 806 px at 1920 (100° HFOV).
  EXPECT_NEAR(s.calibration.projection[0], 805.5 / 3, 0.5);
  EXPECT_DOUBLE_EQ(s.calibration.projection[2], 320);
  EXPECT_DOUBLE_EQ(s.calibration.projection[6], 180);
}

// Object returns that land in the image fall on (or within a few pixels of) the object's
// own pixels, through the written calibration.
TEST(GenerateScene, RadarPointsProjectOntoTheirObject) {
  const SynthOptions o = SmallOptions();
  const int tolerance_px = 3;  // 3 sigma of the angle noise at this resolution
  int inside = 0, total = 0;
  for (uint64_t i = 0; i < 80; ++i) {
    const Scene s = GenerateScene(o, i);
    for (const data::RadarPoint& p : s.radar) {
      if (p.instance < 0 || p.u < 0) continue;
      ++total;
      bool hit = false;
      for (int dy = -tolerance_px; dy <= tolerance_px && !hit; ++dy) {
        for (int dx = -tolerance_px; dx <= tolerance_px && !hit; ++dx) {
          const int u = static_cast<int>(p.u) + dx, v = static_cast<int>(p.v) + dy;
          if (u < 0 || v < 0 || u >= o.width || v >= o.height) continue;
          hit = s.instance_map.at<uint16_t>(v, u) == p.instance;
        }
      }
      inside += hit;
    }
  }
  ASSERT_GT(total, 500);
  EXPECT_GE(static_cast<double>(inside) / total, 0.9) << inside << " of " << total;
}

TEST(GenerateScene, RadarColumnsAreConsistent) {
  const Scene s = GenerateScene(SmallOptions(), 4);
  ASSERT_GT(s.radar.size(), 50u);
  for (const data::RadarPoint& p : s.radar) {
    const float r = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    EXPECT_NEAR(p.range, r, 1e-3) << "point " << p.x << "," << p.y << "," << p.z;
    EXPECT_LE(p.range, 200.5f);
    EXPECT_GE(p.power, 0.f);
    EXPECT_EQ(p.label < 0, p.instance < 0);
    EXPECT_EQ(p.u < 0, p.v < 0);
  }
}

TEST(GenerateScene, PromptsTargetsAndQueryTypes) {
  const SynthOptions o = SmallOptions();
  int radar_only = 0;
  std::set<data::SentencePattern> patterns;
  std::set<data::QueryType> types;
  const int n = 200;
  for (uint64_t i = 0; i < n; ++i) {
    const Scene s = GenerateScene(o, i);
    const data::Annotation& a = s.annotation;
    const int words = CountWords(a.prompt);
    EXPECT_GE(words, 2) << a.id << ": " << a.prompt;
    EXPECT_LE(words, 40) << a.id << ": " << a.prompt;
    EXPECT_GE(a.targets.size(), 1u) << a.id;
    EXPECT_LE(a.targets.size(), 15u) << a.id;
    ASSERT_TRUE(a.query.has_value()) << a.id;
    const data::Query& q = *a.query;
    std::vector<int> ids;
    for (const data::Target& t : a.targets) ids.push_back(t.instance);
    EXPECT_EQ(EvaluateQuery(q, a.objects), ids) << a.id;
    switch (a.query_type) {
      case data::QueryType::kCategory: {
        data::Query only_category;
        only_category.category = q.category;
        EXPECT_EQ(q, only_category) << a.id << ": " << a.prompt;
      } break;
      case data::QueryType::kNumber:
        EXPECT_GE(q.count, 2) << a.id;
        EXPECT_EQ(static_cast<int>(a.targets.size()), q.count) << a.id;
        break;
      case data::QueryType::kExactFeatures:
        EXPECT_TRUE(q.color && q.image_region && UsesRadarAttributes(q)) << a.id;
        break;
      case data::QueryType::kPartialFeatures:
        EXPECT_TRUE(q.color || q.size || q.image_region || UsesRadarAttributes(q)) << a.id;
        EXPECT_EQ(q.count <= 1, true) << a.id;
        break;
    }
    for (const data::Target& t : a.targets) {
      EXPECT_GT(t.mask.Area(), 0u) << a.id;
      EXPECT_EQ(data::BoundingBox(t.mask), t.box) << a.id;
    }
    radar_only += s.radar_only;
    patterns.insert(a.sentence_pattern);
    types.insert(a.query_type);
  }
  EXPECT_GE(static_cast<double>(radar_only) / n, 0.35) << radar_only << " of " << n;
  EXPECT_EQ(patterns.size(), 4u);
  EXPECT_EQ(types.size(), 4u);
}

TEST(Splits, ProportionsFollowWaterVg) {
  EXPECT_EQ(SplitCounts(11568), (std::array<int, 3>{9254, 578, 1736}));
  EXPECT_EQ(SplitCounts(1000), (std::array<int, 3>{800, 50, 150}));
  const std::vector<data::Split> s = AssignSplits(7, 400);
  const std::array<int, 3> want = SplitCounts(400);
  std::array<int, 3> got{};
  for (size_t i = 0; i < s.size(); ++i) {
    ++got[static_cast<int>(s[i])];
    EXPECT_EQ(SplitFor(7, 400, i), s[i]) << "index " << i;
  }
  EXPECT_EQ(got, want);
  EXPECT_NE(AssignSplits(8, 400), s);
}

}  // namespace
}  // namespace potamoi::synth
