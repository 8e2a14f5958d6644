// Printers and drawings: tables, progress bar, plot ticks, overlay.
#include <vector>

#include "client/output/overlay.h"
#include "client/output/plot.h"
#include "client/output/progress.h"
#include "client/output/table.h"
#include "gtest/gtest.h"

namespace potamoi::client::output {
namespace {

TEST(Table, MarkdownAlignsNumbersRight) {
  Table t({"level", "req/s"});
  t.AddRow({"c=1", "9.5"});
  t.AddRow({"c=16", "120.25"});
  EXPECT_EQ(t.ToMarkdown(),
            "| level |  req/s |\n"
            "| ----- | -----: |\n"
            "| c=1   |    9.5 |\n"
            "| c=16  | 120.25 |\n");
}

TEST(Table, CsvQuotesWhenNeeded) {
  Table t({"a", "b"});
  t.AddRow({"x,y", "say \"hi\""});
  t.AddRow({"only"});  // padded
  EXPECT_EQ(t.ToCsv(), "a,b\n\"x,y\",\"say \"\"hi\"\"\"\nonly,\n");
}

TEST(FormatFixed, UndefinedValues) {
  EXPECT_EQ(FormatFixed(1.23456, 2), "1.23");
  EXPECT_EQ(FormatFixed(-1, 2, true), "n/a");
  EXPECT_EQ(FormatFixed(-1, 2), "-1.00");
  EXPECT_EQ(FormatFixed(std::nan(""), 1), "n/a");
}

TEST(ProgressBar, RenderAndDisabledIsSilent) {
  EXPECT_EQ(ProgressBar::Render(0.5, "c=4", 10), "[#####-----]   50%  c=4");
  EXPECT_EQ(ProgressBar::Render(2, "", 4), "[####]  100%  ");
  ProgressBar off(false);
  ::testing::internal::CaptureStderr();
  ::testing::internal::CaptureStdout();
  off.Update(0.5, "x");
  off.Finish();
  EXPECT_EQ(::testing::internal::GetCapturedStdout(), "");
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  EXPECT_FALSE(off.enabled());
}

TEST(NiceStep, OneTwoFive) {
  EXPECT_DOUBLE_EQ(NiceStep(100, 5), 20);
  EXPECT_DOUBLE_EQ(NiceStep(7, 6), 2);
  EXPECT_DOUBLE_EQ(NiceStep(0.9, 6), 0.2);
  EXPECT_DOUBLE_EQ(NiceStep(1000, 4), 500);
}

TEST(DrawLinePlot, DrawsSeriesInTheirColours) {
  PlotSeries s{"p50", {{1, 10}, {2, 20}, {4, 40}}, {"c=1", "c=2", "c=4"}};
  cv::Mat img = DrawLinePlot({s}, {"t", "x", "y", 640, 400});
  ASSERT_EQ(img.rows, 400);
  ASSERT_EQ(img.cols, 640);
  // Some pixels carry the first palette colour (BGR 200, 90, 30).
  int hits = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) hits += img.at<cv::Vec3b>(y, x) == cv::Vec3b(200, 90, 30);
  }
  EXPECT_GT(hits, 50);
}

TEST(DrawOverlay, BoxMaskAndRadarPoint) {
  cv::Mat img(120, 200, CV_8UC3, cv::Scalar(0, 0, 0));
  std::vector<uint8_t> px(120 * 200, 0);
  for (int y = 30; y < 50; ++y) {
    for (int x = 5; x < 25; ++x) px[y * 200 + x] = 1;
  }
  OverlayInput in;
  in.mask = data::EncodeMask(px.data(), 120, 200);
  in.targets.push_back({{40, 10, 70, 40}, 0.9, 3, 12.5, -1.5});
  data::RadarPoint p;
  p.u = 10;
  p.v = 100;
  p.range = 20;
  p.comp_velocity = -4;
  in.radar.push_back(p);
  cv::Mat out = DrawOverlay(img, in);
  ASSERT_EQ(out.size(), img.size());
  // Inside the mask, away from labels: tinted towards amber (B 0, G 200, R 255).
  const cv::Vec3b m = out.at<cv::Vec3b>(45, 15);
  EXPECT_GT(m[2], 80);
  EXPECT_GT(m[1], 60);
  EXPECT_EQ(m[0], 0);
  // The box's bottom edge is green.
  EXPECT_GT(out.at<cv::Vec3b>(40, 55)[1], 200);
  // The radar point is drawn red-ish (approaching).
  const cv::Vec3b r = out.at<cv::Vec3b>(100, 10);
  EXPECT_GT(r[2], r[0]);
  // The input is left alone.
  EXPECT_EQ(img.at<cv::Vec3b>(45, 15), cv::Vec3b(0, 0, 0));
}

}  // namespace
}  // namespace potamoi::client::output
