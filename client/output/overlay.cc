#include "client/output/overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "absl/strings/str_cat.h"
#include "data/file_io.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace potamoi::client::output {
namespace {

const cv::Scalar kMaskColor(0, 200, 255);  // amber
const cv::Scalar kBoxColor(0, 255, 0);

// Red for approaching (negative), blue for moving away, grey near zero; saturates at 5 m/s.
cv::Scalar VelocityColor(double v) {
  const double t = std::clamp(std::abs(v) / 5.0, 0.0, 1.0);
  const double grey = 160 * (1 - t);
  return v < 0 ? cv::Scalar(grey, grey, grey + (255 - grey) * t)
               : cv::Scalar(grey + (255 - grey) * t, grey, grey);
}

void Label(cv::Mat& img, const std::string& text, cv::Point org, double scale,
           const cv::Scalar& color) {
  int baseline = 0;
  const cv::Size sz = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
  org.x = std::clamp(org.x, 0, std::max(0, img.cols - sz.width));
  org.y = std::clamp(org.y, sz.height + 2, std::max(sz.height + 2, img.rows - 2));
  cv::rectangle(img, {org.x, org.y - sz.height - 2}, {org.x + sz.width, org.y + baseline},
                cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, cv::LINE_AA);
}

void DrawMask(cv::Mat& img, const data::RleMask& mask, double alpha) {
  if (mask.empty() || mask.height != img.rows || mask.width != img.cols) return;
  const std::vector<uint8_t> px = data::DecodeMask(mask);
  for (int y = 0; y < img.rows; ++y) {
    auto* row = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < img.cols; ++x) {
      if (!px[static_cast<size_t>(y) * img.cols + x]) continue;
      for (int c = 0; c < 3; ++c) {
        row[x][c] = cv::saturate_cast<uint8_t>((1 - alpha) * row[x][c] + alpha * kMaskColor[c]);
      }
    }
  }
}

std::string Fixed(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

bool PointPixel(const data::RadarPoint& p, const data::Calibration* calib, const cv::Mat& img,
                cv::Point* out) {
  double u = p.u, v = p.v, depth = 1;
  if (calib != nullptr && !calib->Project(p.x, p.y, p.z, &u, &v, &depth)) return false;
  if (!(u >= 0 && v >= 0 && u < img.cols && v < img.rows)) return false;
  *out = cv::Point(static_cast<int>(u), static_cast<int>(v));
  return true;
}

void DrawRadar(cv::Mat& img, const OverlayInput& in, const OverlayOptions& o, double scale) {
  std::vector<std::pair<cv::Point, const data::RadarPoint*>> visible;
  for (const data::RadarPoint& p : in.radar) {
    cv::Point px;
    if (PointPixel(p, in.calibration, img, &px)) visible.emplace_back(px, &p);
  }
  const int radius = std::max(2, img.cols / 400);
  for (const auto& [px, p] : visible) {
    cv::circle(img, px, radius, VelocityColor(p->comp_velocity), cv::FILLED, cv::LINE_AA);
  }
  const bool label_all = static_cast<int>(visible.size()) <= o.max_point_labels;
  int labelled = 0;
  for (const auto& [px, p] : visible) {
    if (labelled >= o.max_point_labels) break;
    bool inside = label_all;
    for (const OverlayTarget& t : in.targets) {
      inside =
          inside || (px.x >= t.box[0] && px.x < t.box[2] && px.y >= t.box[1] && px.y < t.box[3]);
    }
    if (!inside) continue;
    Label(img, absl::StrCat(Fixed(p->range, 1), "m ", Fixed(p->comp_velocity, 1), "m/s"),
          {px.x + radius + 1, px.y - radius}, 0.35 * scale, VelocityColor(p->comp_velocity));
    ++labelled;
  }
}

}  // namespace

cv::Mat DrawOverlay(const cv::Mat& bgr, const OverlayInput& input, const OverlayOptions& o) {
  cv::Mat img = bgr.clone();
  // Text and lines scale with the frame so 320-px and 1920-px frames both stay legible.
  const double scale = std::max(0.6, img.cols / 960.0);
  const int thickness = std::max(1, static_cast<int>(std::lround(2 * scale)));
  DrawMask(img, input.mask, o.mask_alpha);
  DrawRadar(img, input, o, scale);
  for (size_t i = 0; i < input.targets.size(); ++i) {
    const OverlayTarget& t = input.targets[i];
    const cv::Point p1(static_cast<int>(t.box[0]), static_cast<int>(t.box[1]));
    const cv::Point p2(static_cast<int>(t.box[2]), static_cast<int>(t.box[3]));
    cv::rectangle(img, p1, p2, kBoxColor, thickness, cv::LINE_AA);
    std::string text = absl::StrCat("#", i, " ", Fixed(t.score, 2));
    if (t.radar_point_count > 0) {
      absl::StrAppend(&text, " ", Fixed(t.range_m, 1), "m ", Fixed(t.radial_velocity_mps, 1),
                      "m/s (", t.radar_point_count, t.radar_from_box ? " pts in box)" : " pts)");
    }
    Label(img, text, {p1.x, p1.y - 3}, 0.5 * scale, kBoxColor);
  }
  return img;
}

absl::Status WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  std::vector<uchar> png;
  bool ok = false;
  try {
    ok = cv::imencode(".png", image, png);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat(path.string(), ": ", e.what()));
  }
  if (!ok) return absl::InternalError(absl::StrCat(path.string(), ": cannot encode PNG"));
  // Whole or not at all, as every output file of the client.
  return data::WriteFileAtomically(
      path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace potamoi::client::output
