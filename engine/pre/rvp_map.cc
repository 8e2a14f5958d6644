#include "engine/pre/rvp_map.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "absl/strings/str_cat.h"

namespace potamoi::engine::pre {
namespace {

struct Hit {
  int64_t pixel;  // row * W + col
  double range;
  int index;  // input order, for the first-on-ties rule
  float range_f, velocity, power;
};

// False for NaN and infinities too.
bool Plausible(float value) { return std::abs(value) <= kMaxRadarMagnitude; }

double Det3(const std::array<double, 9>& k) {
  return k[0] * (k[4] * k[8] - k[5] * k[7]) - k[1] * (k[3] * k[8] - k[5] * k[6]) +
         k[2] * (k[3] * k[7] - k[4] * k[6]);
}

}  // namespace

absl::Status ValidateCalibration(const Calibration& c) {
  for (size_t i = 0; i < c.intrinsics.size(); ++i) {
    if (!std::isfinite(c.intrinsics[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat("calibration.intrinsics[", i, "] is not finite (", c.intrinsics[i], ")"));
    }
  }
  for (size_t i = 0; i < c.radar_to_camera.size(); ++i) {
    if (!std::isfinite(c.radar_to_camera[i])) {
      return absl::InvalidArgumentError(absl::StrCat(
          "calibration.radar_to_camera[", i, "] is not finite (", c.radar_to_camera[i], ")"));
    }
  }
  if (Det3(c.intrinsics) == 0) {
    return absl::InvalidArgumentError("calibration.intrinsics: K (3x3) is singular");
  }
  // Points are kept by their camera depth; any other last row would mirror or shear them.
  const auto& k = c.intrinsics;
  if (k[6] != 0 || k[7] != 0 || !(k[8] > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("calibration.intrinsics: expected K's last row [0, 0, k] with k > 0, got [",
                     k[6], ", ", k[7], ", ", k[8], "]"));
  }
  const auto& t = c.radar_to_camera;
  if (t[12] != 0 || t[13] != 0 || t[14] != 0 || t[15] != 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("calibration.radar_to_camera: expected a last row [0, 0, 0, 1], got [", t[12],
                     ", ", t[13], ", ", t[14], ", ", t[15], "]"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Calibration> MakeCalibration(std::span<const double> intrinsics,
                                            std::span<const double> radar_to_camera) {
  Calibration c;
  if (intrinsics.size() == 9) {
    std::copy(intrinsics.begin(), intrinsics.end(), c.intrinsics.begin());
  } else if (intrinsics.size() == 12) {
    if (intrinsics[3] != 0 || intrinsics[7] != 0 || intrinsics[11] != 0) {
      return absl::InvalidArgumentError(
          "calibration.intrinsics: a 3x4 projection needs a zero fourth column ([K | 0])");
    }
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) c.intrinsics[r * 3 + k] = intrinsics[r * 4 + k];
    }
  } else {
    return absl::InvalidArgumentError(absl::StrCat(
        "calibration.intrinsics: expected 9 (3x3) or 12 (3x4) values, got ", intrinsics.size()));
  }
  if (radar_to_camera.size() != 16) {
    return absl::InvalidArgumentError(absl::StrCat(
        "calibration.radar_to_camera: expected 16 (4x4) values, got ", radar_to_camera.size()));
  }
  std::copy(radar_to_camera.begin(), radar_to_camera.end(), c.radar_to_camera.begin());
  if (auto s = ValidateCalibration(c); !s.ok()) return s;
  return c;
}

RvpBuilder::RvpBuilder(const PreprocessConfig& config) : config_(config) {}

void RvpBuilder::Build(std::span<const RadarPoint> points, const Calibration& calib,
                       const ResizeGeometry& g, float* out, RvpResult* result) const {
  const int h = g.input_h, w = g.input_w;
  const int64_t plane = int64_t{h} * w;
  std::fill(out, out + 3 * plane, 0.0f);
  result->projected.clear();
  result->points_dropped = 0;
  std::vector<Hit> hits;
  hits.reserve(points.size());
  const auto& t = calib.radar_to_camera;
  const auto& k = calib.intrinsics;
  for (size_t i = 0; i < points.size(); ++i) {
    const RadarPoint& p = points[i];
    if (!Plausible(p.x) || !Plausible(p.y) || !Plausible(p.z) || !Plausible(p.velocity) ||
        !Plausible(p.power) || !Plausible(p.range)) {
      ++result->points_dropped;
      continue;
    }
    const double x = p.x, y = p.y, z = p.z;
    const double range =
        p.range >= 0 ? static_cast<double>(p.range) : std::sqrt(x * x + y * y + z * z);
    // xc = T · [x y z 1]; uvw = [K | 0] · xc, summed left to right as numpy's small matmul.
    double xc[3];
    for (int r = 0; r < 3; ++r) {
      xc[r] = t[r * 4 + 0] * x + t[r * 4 + 1] * y + t[r * 4 + 2] * z + t[r * 4 + 3];
    }
    const double xc3 = t[12] * x + t[13] * y + t[14] * z + t[15];
    double uvw[3];
    for (int r = 0; r < 3; ++r) {
      uvw[r] = k[r * 3 + 0] * xc[0] + k[r * 3 + 1] * xc[1] + k[r * 3 + 2] * xc[2] + 0.0 * xc3;
    }
    const double u = uvw[0] / uvw[2], v = uvw[1] / uvw[2];
    if (!(xc[2] > 0 && u >= 0 && u < g.orig_w && v >= 0 && v < g.orig_h)) {
      ++result->points_dropped;
      continue;
    }
    const double xi = u * g.scale_x + g.pad_x, yi = v * g.scale_y + g.pad_y;
    const int col = std::min(static_cast<int>(std::floor(xi)), w - 1);
    const int row = std::min(static_cast<int>(std::floor(yi)), h - 1);
    hits.push_back({int64_t{row} * w + col, range, static_cast<int>(i), static_cast<float>(range),
                    p.velocity, p.power});
    // A double just below the frame's edge can round up to it as a float; Run refuses a
    // point on the edge (and with it the whole batch), so keep it inside.
    const auto inside = [](double x, int side) {
      return std::min(static_cast<float>(x), std::nextafter(static_cast<float>(side), 0.0f));
    };
    result->projected.push_back(
        {inside(u, g.orig_w), inside(v, g.orig_h), static_cast<float>(range), p.velocity});
  }
  // Per pixel, the smallest range wins; on equal ranges the first point does.
  std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) {
    if (a.pixel != b.pixel) return a.pixel < b.pixel;
    if (a.range != b.range) return a.range < b.range;
    return a.index < b.index;
  });
  float mean[3], std[3];
  for (int c = 0; c < 3; ++c) {
    mean[c] = static_cast<float>(config_.rvp_mean[c]);
    std[c] = static_cast<float>(config_.rvp_std[c]);
  }
  for (size_t i = 0; i < hits.size(); ++i) {
    if (i > 0 && hits[i].pixel == hits[i - 1].pixel) continue;
    const Hit& hit = hits[i];
    float v[3] = {hit.range_f, hit.velocity, hit.power};
    for (int c = 0; c < 3; ++c) {
      out[c * plane + hit.pixel] = config_.rvp_standardize ? (v[c] - mean[c]) / std[c] : v[c];
    }
  }
}

}  // namespace potamoi::engine::pre
