#include "data/calibration.h"

#include <cmath>
#include <vector>

#include "data/file_io.h"
#include "data/internal/number_text.h"
#include "data/internal/status_macros.h"
#include "data/internal/text.h"

namespace potamoi::data {

bool Calibration::Project(double x, double y, double z, double* u, double* v, double* depth) const {
  const double p[4] = {x, y, z, 1.0};
  double cam[4];
  for (int r = 0; r < 4; ++r) {
    cam[r] = 0;
    for (int c = 0; c < 4; ++c) cam[r] += t_camera_radar[r * 4 + c] * p[c];
  }
  double uvw[3];
  for (int r = 0; r < 3; ++r) {
    uvw[r] = 0;
    for (int c = 0; c < 4; ++c) uvw[r] += projection[r * 4 + c] * cam[c];
  }
  if (depth != nullptr) *depth = uvw[2];
  if (!(uvw[2] > 0)) return false;
  if (u != nullptr) *u = uvw[0] / uvw[2];
  if (v != nullptr) *v = uvw[1] / uvw[2];
  return true;
}

Calibration MakeCalibration(double fx, double fy, double cx, double cy,
                            const std::array<double, 16>& t_camera_radar) {
  Calibration c;
  c.t_camera_radar = t_camera_radar;
  c.projection = {fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0};
  return c;
}

std::array<double, 9> CameraMatrix(const Calibration& calib) {
  std::array<double, 9> k;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) k[r * 3 + c] = calib.projection[r * 4 + c];
  }
  return k;
}

std::array<double, 16> RadarToCameraForCameraMatrix(const Calibration& calib) {
  const auto& p = calib.projection;
  std::array<double, 16> t = calib.t_camera_radar;
  const double offset[3] = {p[3], p[7], p[11]};
  if (offset[0] == 0 && offset[1] == 0 && offset[2] == 0) return t;
  // K^-1 * offset by Cramer's rule: column c of K replaced by the offset.
  const auto k = CameraMatrix(calib);
  const auto det3 = [](const std::array<double, 9>& m) {
    return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
           m[2] * (m[3] * m[7] - m[4] * m[6]);
  };
  const double det = det3(k);
  if (det == 0) return t;
  for (int c = 0; c < 3; ++c) {
    std::array<double, 9> m = k;
    for (int r = 0; r < 3; ++r) m[r * 3 + c] = offset[r];
    t[c * 4 + 3] += det3(m) / det;  // row c of the translation column
  }
  return t;
}

Intrinsics GetIntrinsics(const Calibration& calib) {
  const auto& p = calib.projection;
  return Intrinsics{.fx = p[0], .fy = p[5], .cx = p[2], .cy = p[6]};
}

bool ProjectToPixel(const Calibration& calib, double x, double y, double z, int width, int height,
                    int* u, int* v) {
  double fu, fv;
  if (!calib.Project(x, y, z, &fu, &fv, nullptr)) return false;
  // nearbyint in the default mode rounds half to even, as numpy.round does.
  const double ru = std::nearbyint(fu), rv = std::nearbyint(fv);
  if (!(ru >= 0 && ru < width && rv >= 0 && rv < height)) return false;
  if (u != nullptr) *u = static_cast<int>(ru);
  if (v != nullptr) *v = static_cast<int>(rv);
  return true;
}

namespace {

template <size_t N>
void AppendLine(std::string_view name, const std::array<double, N>& values, std::string* out) {
  internal::Append(out, name, ":");
  for (double v : values) internal::Append(out, " ", internal::FormatDouble(v));
  out->push_back('\n');
}

// Parses one line's numbers into `values`, skipping a leading non-numeric name token.
template <size_t N>
absl::Status ParseLine(std::string_view line, std::string_view source, int line_no,
                       std::string_view what, std::array<double, N>* values) {
  std::vector<std::string_view> tokens = internal::SplitWhitespace(line);
  if (!tokens.empty() && !internal::ParseDouble(tokens.front()).has_value()) {
    tokens.erase(tokens.begin());
  }
  if (tokens.size() != N) {
    return absl::InvalidArgumentError(internal::Cat(source, ":", line_no, ": ", what, ": expected ",
                                                    N, " numbers, got ", tokens.size()));
  }
  for (size_t i = 0; i < N; ++i) {
    const std::optional<double> v = internal::ParseDouble(tokens[i]);
    if (!v.has_value()) {
      return absl::InvalidArgumentError(internal::Cat(source, ":", line_no, ": ", what, ": value ",
                                                      i, " '", tokens[i], "' is not a number"));
    }
    (*values)[i] = *v;
  }
  return absl::OkStatus();
}

}  // namespace

std::string FormatCalibration(const Calibration& calib) {
  std::string out;
  AppendLine("t_camera_radar", calib.t_camera_radar, &out);
  AppendLine("camera_projection", calib.projection, &out);
  return out;
}

absl::StatusOr<Calibration> ParseCalibration(std::string_view text, std::string_view source) {
  Calibration calib;
  int line_no = 0, data_lines = 0;
  for (std::string_view line : internal::Split(text, '\n')) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
    ++data_lines;
    if (data_lines == 1) {
      POTAMOI_DATA_RETURN_IF_ERROR(
          ParseLine(line, source, line_no, "t_camera_radar (4x4)", &calib.t_camera_radar));
    } else if (data_lines == 2) {
      POTAMOI_DATA_RETURN_IF_ERROR(
          ParseLine(line, source, line_no, "camera_projection (3x4)", &calib.projection));
    } else {
      return absl::InvalidArgumentError(
          internal::Cat(source, ":", line_no, ": unexpected third non-blank line"));
    }
  }
  if (data_lines != 2) {
    return absl::InvalidArgumentError(internal::Cat(
        source, ": expected 2 lines (t_camera_radar, camera_projection), got ", data_lines));
  }
  return calib;
}

absl::StatusOr<Calibration> ReadCalibrationFile(const std::filesystem::path& path) {
  POTAMOI_DATA_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseCalibration(text, path.string());
}

absl::Status WriteCalibrationFile(const std::filesystem::path& path, const Calibration& calib) {
  return WriteFileAtomically(path, FormatCalibration(calib));
}

}  // namespace potamoi::data
