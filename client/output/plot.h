// A small line-plot renderer on OpenCV (axes, "nice" ticks, grid, legend, point labels),
// used for bench's latency-throughput plot (--plot).
//
// Usage:
//   PlotSeries p50{"p50", {{12.1, 80.5}, {20.3, 95.0}}};
//   cv::Mat img = DrawLinePlot({p50}, {.title = "latency vs throughput",
//                                      .x_label = "req/s", .y_label = "ms"});
//   WritePng("plot.png", img);   // overlay.h
//
// Thread-safe: pure function.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "opencv2/core/mat.hpp"

namespace potamoi::client::output {

struct PlotSeries {
  std::string name;
  std::vector<std::pair<double, double>> points;  // (x, y), drawn in the given order
  std::vector<std::string> point_labels;          // optional, one per point
};

struct PlotOptions {
  std::string title;
  std::string x_label;
  std::string y_label;
  int width = 960;
  int height = 600;
};

// Axes start at 0 and extend to a nice value above the largest point. Non-finite points
// are skipped. Series colours come from a fixed palette in order.
cv::Mat DrawLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options);

// The tick step for an axis of `span` with about `target` ticks: 1, 2 or 5 times a power
// of ten. For tests.
double NiceStep(double span, int target);

}  // namespace potamoi::client::output
