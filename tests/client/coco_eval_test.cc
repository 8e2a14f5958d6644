// Hand-computed COCO AP/AR cases for client/eval/coco_eval.h.
#include "client/eval/coco_eval.h"

#include <vector>

#include "gtest/gtest.h"

namespace potamoi::client::eval {
namespace {

constexpr double kTol = 1e-12;

Detection Det(Box b, double score) { return Detection{b, score}; }

TEST(Linspace, MatchesNumpyEndpoints) {
  std::vector<double> iou = Linspace(0.5, 0.95, 10);
  ASSERT_EQ(iou.size(), 10u);
  EXPECT_EQ(iou.front(), 0.5);
  EXPECT_EQ(iou.back(), 0.95);
  std::vector<double> rec = Linspace(0, 1, 101);
  ASSERT_EQ(rec.size(), 101u);
  EXPECT_EQ(rec[50], 0.5);
  EXPECT_EQ(rec[100], 1.0);
  // numpy.linspace(0, 1, 101)[29] == 29 * 0.01, not the literal 0.29.
  EXPECT_EQ(rec[29], 29 * 0.01);
}

TEST(BoxIou, OverlapTouchAndDegenerate) {
  EXPECT_NEAR(BoxIou({0, 0, 10, 10}, {0, 0, 10, 6.2}), 0.62, kTol);
  EXPECT_NEAR(BoxIou({0, 0, 10, 10}, {5, 0, 15, 10}), 50.0 / 150.0, kTol);
  EXPECT_EQ(BoxIou({0, 0, 10, 10}, {10, 0, 20, 10}), 0);  // touching edges
  EXPECT_EQ(BoxIou({0, 0, 0, 0}, {0, 0, 0, 0}), 0);       // zero union
}

TEST(EvaluateBoxes, PerfectDetectionScoresOne) {
  CocoResult r = EvaluateBoxes({{{{10, 20, 110, 70}}, {Det({10, 20, 110, 70}, 0.9)}}});
  EXPECT_NEAR(r.ap, 1, kTol);
  EXPECT_NEAR(r.ap50, 1, kTol);
  EXPECT_NEAR(r.ap75, 1, kTol);
  EXPECT_NEAR(r.ar, 1, kTol);
  EXPECT_EQ(r.num_ground_truth, 1);
  EXPECT_EQ(r.num_detections, 1);
}

TEST(EvaluateBoxes, IouBetweenThresholdsCountsOnlyLowerOnes) {
  // IoU 0.62 matches at 0.50, 0.55, 0.60 and misses at the seven higher thresholds.
  CocoResult r = EvaluateBoxes({{{{0, 0, 10, 10}}, {Det({0, 0, 10, 6.2}, 0.5)}}});
  EXPECT_NEAR(r.ap50, 1, kTol);
  EXPECT_NEAR(r.ap75, 0, kTol);
  EXPECT_NEAR(r.ap, 0.3, kTol);
  EXPECT_NEAR(r.ar, 0.3, kTol);
}

TEST(EvaluateBoxes, RanksDetectionsAcrossSamples) {
  // Merged order: TP (0.9, sample A), FP (0.8, B), TP (0.7, B). Recall 0.5, 0.5, 1;
  // precision 1, 1/2, 2/3 -> monotone 1, 2/3, 2/3: 51 recall thresholds <= 0.5 read 1,
  // the other 50 read 2/3.
  std::vector<SampleBoxes> samples = {
      {{{0, 0, 10, 10}}, {Det({0, 0, 10, 10}, 0.9)}},
      {{{50, 50, 60, 60}}, {Det({100, 100, 110, 110}, 0.8), Det({50, 50, 60, 60}, 0.7)}},
  };
  CocoResult r = EvaluateBoxes(samples);
  const double expected = (51 + 50 * (2.0 / 3.0)) / 101;
  EXPECT_NEAR(r.ap50, expected, kTol);
  EXPECT_NEAR(r.ap, expected, kTol);
  EXPECT_NEAR(r.ar, 1, kTol);
  EXPECT_EQ(r.num_detections, 3);
}

TEST(EvaluateBoxes, MultiTargetSampleWithFalsePositiveFirst) {
  // Three targets; scores: FP 0.95, TP 0.9, TP 0.8. Recall 0, 1/3, 2/3; precision
  // 0, 1/2, 2/3 -> monotone 2/3 everywhere; thresholds 0.00..0.66 (67) read 2/3.
  std::vector<SampleBoxes> samples = {{
      {{0, 0, 10, 10}, {20, 0, 30, 10}, {40, 0, 50, 10}},
      {Det({100, 100, 120, 120}, 0.95), Det({0, 0, 10, 10}, 0.9), Det({20, 0, 30, 10}, 0.8)},
  }};
  CocoResult r = EvaluateBoxes(samples);
  EXPECT_NEAR(r.ap50, 67 * (2.0 / 3.0) / 101, kTol);
  EXPECT_NEAR(r.ap, 67 * (2.0 / 3.0) / 101, kTol);
  EXPECT_NEAR(r.ar, 2.0 / 3.0, kTol);
  EXPECT_EQ(r.num_ground_truth, 3);
}

TEST(EvaluateBoxes, GreedyMatchingByScoreNotOptimal) {
  // det1 (0.9) overlaps A by 0.54 and B by 0.67 and takes B; det2 (0.8) is exactly B but
  // B is taken and A is at 0.33: a false positive at IoU 0.5, as in pycocotools.
  std::vector<SampleBoxes> samples = {{
      {{0, 0, 10, 10}, {5, 0, 15, 10}},
      {Det({3, 0, 13, 10}, 0.9), Det({5, 0, 15, 10}, 0.8)},
  }};
  CocoResult r = EvaluateBoxes(samples);
  // Recall 0.5, 0.5; precision 1, 0.5 -> thresholds <= 0.5 read 1, the rest 0.
  EXPECT_NEAR(r.ap50, 51.0 / 101, kTol);
  EXPECT_NEAR(r.recall_per_iou[0], 0.5, kTol);
}

TEST(EvaluateBoxes, EqualScoresKeepInputOrder) {
  // Same score: the FP listed first ranks first (stable sort), so precision starts at 0.
  std::vector<SampleBoxes> fp_first = {
      {{{0, 0, 10, 10}}, {Det({50, 50, 60, 60}, 0.5), Det({0, 0, 10, 10}, 0.5)}}};
  std::vector<SampleBoxes> tp_first = {
      {{{0, 0, 10, 10}}, {Det({0, 0, 10, 10}, 0.5), Det({50, 50, 60, 60}, 0.5)}}};
  EXPECT_NEAR(EvaluateBoxes(fp_first).ap50, 0.5, kTol);  // monotone precision 1/2
  EXPECT_NEAR(EvaluateBoxes(tp_first).ap50, 1, kTol);
}

TEST(EvaluateBoxes, MaxDetsCutsLowestScores) {
  SampleBoxes s;
  s.ground_truth = {{0, 0, 10, 10}};
  for (int i = 0; i < 100; ++i) s.detections.push_back(Det({50, 50, 60, 60}, 0.9));
  s.detections.push_back(Det({0, 0, 10, 10}, 0.1));  // 101st: cut
  CocoResult r = EvaluateBoxes({s});
  EXPECT_EQ(r.num_detections, 100);
  EXPECT_NEAR(r.ap, 0, kTol);
  EXPECT_NEAR(r.ar, 0, kTol);
  CocoParams p = DefaultCocoParams();
  p.max_dets = 101;
  EXPECT_NEAR(EvaluateBoxes({s}, p).ar, 1, kTol);
}

TEST(EvaluateBoxes, SampleWithoutTargetsAddsFalsePositives) {
  std::vector<SampleBoxes> samples = {
      {{{0, 0, 10, 10}}, {Det({0, 0, 10, 10}, 0.5)}},
      {{}, {Det({0, 0, 10, 10}, 0.9)}},  // nothing to find, answered anyway
      {{}, {}},                          // skipped entirely
  };
  CocoResult r = EvaluateBoxes(samples);
  // FP (0.9) then TP (0.5): precision 0, 1/2 -> monotone 1/2.
  EXPECT_NEAR(r.ap, 0.5, kTol);
  EXPECT_NEAR(r.ar, 1, kTol);
}

TEST(EvaluateBoxes, MissedTargetsWithoutDetectionsScoreZero) {
  CocoResult r = EvaluateBoxes({{{{0, 0, 10, 10}}, {}}});
  EXPECT_NEAR(r.ap, 0, kTol);
  EXPECT_NEAR(r.ar, 0, kTol);
}

TEST(EvaluateBoxes, NoGroundTruthIsUndefined) {
  CocoResult r = EvaluateBoxes({{{}, {Det({0, 0, 1, 1}, 0.5)}}});
  EXPECT_EQ(r.ap, -1);
  EXPECT_EQ(r.ap50, -1);
  EXPECT_EQ(r.ar, -1);
  EXPECT_EQ(EvaluateBoxes({}).ap, -1);
}

}  // namespace
}  // namespace potamoi::client::eval
