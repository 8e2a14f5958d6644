// WaterScenes calibration files (calib/<frame>.txt) and pinhole helpers around the
// Calibration struct declared in data/sample.h.
//
// File layout (docs/dataset.md), two non-blank lines, each an optional name token followed
// by space-separated numbers, row-major:
//   t_camera_radar: <16 numbers: 4x4 radar->camera extrinsic>
//   camera_projection: <12 numbers: 3x4 projection [K | 0]>
// Lines are identified by position; the leading token is skipped whatever it says (a first
// token that parses as a number is taken as data, so unnamed lines are accepted too).
//
// Usage:
//   Calibration c = MakeCalibration(1000, 1000, 960, 540, t_camera_radar);
//   int u, v;
//   if (ProjectToPixel(c, p.x, p.y, p.z, 1920, 1080, &u, &v)) { ... }
//
// All functions are thread-safe (no shared state).
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "data/sample.h"

namespace potamoi::data {

struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// Builds P = [K | 0] with K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] and the given row-major
// 4x4 radar->camera extrinsic.
Calibration MakeCalibration(double fx, double fy, double cx, double cy,
                            const std::array<double, 16>& t_camera_radar);

// K as a row-major 3x3, taken from the first three columns of the projection.
std::array<double, 9> CameraMatrix(const Calibration& calib);
// The radar->camera extrinsic that goes with CameraMatrix when a consumer takes only
// (K, extrinsic), as the service does: P = [K | p] projects like K [I | K^-1 p], so K^-1 p
// joins the extrinsic's translation. The extrinsic itself for [K | 0] (or a singular K).
std::array<double, 16> RadarToCameraForCameraMatrix(const Calibration& calib);
// fx = P[0][0], fy = P[1][1], cx = P[0][2], cy = P[1][2].
Intrinsics GetIntrinsics(const Calibration& calib);

// Projects a radar-frame point and rounds to a pixel (round half to even, like numpy.round).
// Returns true and sets *u, *v (either may be null) when depth > 0 and the rounded pixel
// lies in [0, width) x [0, height); otherwise returns false and leaves them untouched.
bool ProjectToPixel(const Calibration& calib, double x, double y, double z, int width, int height,
                    int* u, int* v);

// Text form of a calib file. Numbers use the shortest representation that parses back to
// the same double, so Format -> Parse is exact and the output is deterministic.
std::string FormatCalibration(const Calibration& calib);
// Parses the text form. `source` (a file name) prefixes error messages. InvalidArgument
// naming the line on a wrong count of numbers, a non-numeric token, or a wrong line count.
absl::StatusOr<Calibration> ParseCalibration(std::string_view text,
                                             std::string_view source = "calib");

// File wrappers: NotFound when the file is missing; errors otherwise as above.
absl::StatusOr<Calibration> ReadCalibrationFile(const std::filesystem::path& path);
absl::Status WriteCalibrationFile(const std::filesystem::path& path, const Calibration& calib);

}  // namespace potamoi::data
