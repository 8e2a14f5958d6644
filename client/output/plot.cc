#include "client/output/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "opencv2/imgproc.hpp"

namespace potamoi::client::output {
namespace {

const cv::Scalar kPalette[] = {{200, 90, 30},  {40, 160, 40}, {30, 30, 210},
                               {160, 40, 160}, {0, 150, 200}, {90, 90, 90}};
const cv::Scalar kInk(40, 40, 40);
const cv::Scalar kGrid(225, 225, 225);

std::string TickText(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

void Text(cv::Mat& img, const std::string& s, cv::Point org, double scale, const cv::Scalar& c,
          bool center = false) {
  if (center) {
    int base = 0;
    org.x -= cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base).width / 2;
  }
  cv::putText(img, s, org, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

}  // namespace

double NiceStep(double span, int target) {
  if (!(span > 0) || target < 1) return 1;
  const double raw = span / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f <= 1 ? 1 : f <= 2 ? 2 : f <= 5 ? 5 : 10) * mag;
}

cv::Mat DrawLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& o) {
  cv::Mat img(o.height, o.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 95, right = 30 + 110, top = 50, bottom = 70;
  const cv::Rect area(left, top, o.width - left - right, o.height - top - bottom);
  double max_x = 0, max_y = 0;
  for (const PlotSeries& s : series) {
    for (auto [x, y] : s.points) {
      if (std::isfinite(x) && std::isfinite(y)) {
        max_x = std::max(max_x, x);
        max_y = std::max(max_y, y);
      }
    }
  }
  const double step_x = NiceStep(max_x > 0 ? max_x : 1, 6);
  const double step_y = NiceStep(max_y > 0 ? max_y : 1, 6);
  const double end_x = std::max(step_x, std::ceil(max_x * 1.05 / step_x) * step_x);
  const double end_y = std::max(step_y, std::ceil(max_y * 1.05 / step_y) * step_y);
  auto to_px = [&](double x, double y) {
    return cv::Point(area.x + static_cast<int>(std::lround(x / end_x * area.width)),
                     area.y + area.height - static_cast<int>(std::lround(y / end_y * area.height)));
  };
  for (double v = 0; v <= end_x + step_x * 1e-9; v += step_x) {
    const cv::Point p = to_px(v, 0);
    cv::line(img, {p.x, area.y}, {p.x, area.y + area.height}, kGrid, 1);
    Text(img, TickText(v), {p.x, p.y + 20}, 0.45, kInk, true);
  }
  for (double v = 0; v <= end_y + step_y * 1e-9; v += step_y) {
    const cv::Point p = to_px(0, v);
    cv::line(img, {area.x, p.y}, {area.x + area.width, p.y}, kGrid, 1);
    int base = 0;
    const int w = cv::getTextSize(TickText(v), cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base).width;
    Text(img, TickText(v), {area.x - 8 - w, p.y + 5}, 0.45, kInk);
  }
  cv::rectangle(img, area, kInk, 1);
  Text(img, o.title, {o.width / 2, 30}, 0.7, kInk, true);
  Text(img, o.x_label, {area.x + area.width / 2, o.height - 20}, 0.55, kInk, true);
  // Vertical y label: draw horizontally on a strip and rotate it.
  cv::Mat strip(30, area.height, CV_8UC3, cv::Scalar(255, 255, 255));
  Text(strip, o.y_label, {area.height / 2, 21}, 0.55, kInk, true);
  cv::rotate(strip, strip, cv::ROTATE_90_COUNTERCLOCKWISE);
  strip.copyTo(img(cv::Rect(5, area.y, strip.cols, strip.rows)));

  for (size_t i = 0; i < series.size(); ++i) {
    const PlotSeries& s = series[i];
    const cv::Scalar color = kPalette[i % std::size(kPalette)];
    std::vector<cv::Point> pts;
    for (size_t k = 0; k < s.points.size(); ++k) {
      const auto [x, y] = s.points[k];
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      pts.push_back(to_px(x, y));
      if (k < s.point_labels.size() && !s.point_labels[k].empty()) {
        Text(img, s.point_labels[k], pts.back() + cv::Point(6, -6), 0.4, color);
      }
    }
    if (pts.size() > 1) cv::polylines(img, pts, false, color, 2, cv::LINE_AA);
    for (const cv::Point& p : pts) cv::circle(img, p, 4, color, cv::FILLED, cv::LINE_AA);
    // Legend entry.
    const cv::Point lg(area.x + area.width + 15, area.y + 20 + 22 * static_cast<int>(i));
    cv::line(img, lg, lg + cv::Point(24, 0), color, 2, cv::LINE_AA);
    Text(img, s.name, lg + cv::Point(30, 5), 0.5, kInk);
  }
  return img;
}

}  // namespace potamoi::client::output
