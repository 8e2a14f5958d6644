// Hand-computed mIoU cases for client/eval/mask_iou.h.
#include "client/eval/mask_iou.h"

#include <cmath>
#include <vector>

#include "gtest/gtest.h"

namespace potamoi::client::eval {
namespace {

// Row-major 0/1 picture -> RLE.
data::RleMask Mask(int h, int w, const std::vector<uint8_t>& pixels) {
  return data::EncodeMask(pixels.data(), h, w);
}

TEST(CompareMasks, CountsTheFourCells) {
  // 4x4: ground truth is the left two columns of the top two rows plus ... (4 px);
  // the prediction covers 2 of them and 2 background pixels.
  data::RleMask gt = Mask(4, 4,
                          {1, 1, 0, 0,  //
                           1, 1, 0, 0,  //
                           0, 0, 0, 0,  //
                           0, 0, 0, 0});
  data::RleMask pred = Mask(4, 4,
                            {0, 1, 1, 0,  //
                             0, 1, 1, 0,  //
                             0, 0, 0, 0,  //
                             0, 0, 0, 0});
  absl::StatusOr<MaskConfusion> c = CompareMasks(gt, pred);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->true_positive, 2u);
  EXPECT_EQ(c->false_positive, 2u);
  EXPECT_EQ(c->false_negative, 2u);
  EXPECT_EQ(c->true_negative, 10u);
  EXPECT_DOUBLE_EQ(c->ForegroundIou(), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(c->BackgroundIou(), 10.0 / 14.0);
  EXPECT_DOUBLE_EQ(c->MeanIou(), (2.0 / 6.0 + 10.0 / 14.0) / 2);
}

TEST(CompareMasks, EmptyPredictionIsAllBackground) {
  data::RleMask gt = Mask(2, 3, {1, 0, 0, 1, 0, 0});
  absl::StatusOr<MaskConfusion> c = CompareMasks(gt, data::RleMask{});
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->false_negative, 2u);
  EXPECT_EQ(c->true_negative, 4u);
  EXPECT_DOUBLE_EQ(c->ForegroundIou(), 0);
  EXPECT_DOUBLE_EQ(c->MeanIou(), (0 + 4.0 / 6.0) / 2);
}

TEST(CompareMasks, SizeMismatchIsInvalidArgument) {
  absl::StatusOr<MaskConfusion> c =
      CompareMasks(Mask(2, 2, {1, 0, 0, 0}), Mask(2, 3, {1, 0, 0, 0, 0, 0}));
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(MaskConfusion, DatasetLevelIsNotTheMeanOfSamples) {
  // Sample 1: perfect on a 1-pixel target in 4 pixels. Sample 2: misses a 3-pixel target.
  MaskConfusion a = *CompareMasks(Mask(2, 2, {1, 0, 0, 0}), Mask(2, 2, {1, 0, 0, 0}));
  MaskConfusion b = *CompareMasks(Mask(2, 2, {1, 1, 1, 0}), Mask(2, 2, {0, 0, 0, 0}));
  MaskConfusion total = a;
  total.Add(b);
  // TP 1, FN 3, FP 0, TN 4: fg 1/4, bg 4/7.
  EXPECT_DOUBLE_EQ(total.ForegroundIou(), 0.25);
  EXPECT_DOUBLE_EQ(total.BackgroundIou(), 4.0 / 7.0);
  EXPECT_DOUBLE_EQ(total.MeanIou(), (0.25 + 4.0 / 7.0) / 2);
  EXPECT_NE(total.MeanIou(), (a.MeanIou() + b.MeanIou()) / 2);
}

TEST(MaskConfusion, UndefinedClassIsLeftOutOfTheMean) {
  // All background everywhere: foreground IoU is 0/0 (NaN), mIoU = background IoU = 1.
  MaskConfusion c = *CompareMasks(Mask(1, 2, {0, 0}), Mask(1, 2, {0, 0}));
  EXPECT_TRUE(std::isnan(c.ForegroundIou()));
  EXPECT_DOUBLE_EQ(c.MeanIou(), 1);
  EXPECT_TRUE(std::isnan(MaskConfusion{}.MeanIou()));
}

}  // namespace
}  // namespace potamoi::client::eval
