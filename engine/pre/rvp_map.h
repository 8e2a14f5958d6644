// The radar "RVP" map (spec §8.8): radar points projected into the camera image and
// written as single pixels of a 3-channel map (range m, compensated velocity m/s,
// power dB) at the model input size; zeros elsewhere.
//
//   POTAMOI_RETURN_IF_ERROR(ValidateCalibration(calib));
//   RvpBuilder rvp(config);
//   RvpResult r;
//   rvp.Build(points, calib, geometry, out /*[3, H, W]*/, &r);
//
// Mirrors tools/reference/potamoi_ref/preprocess.py build_rvp exactly:
//   - range = the point's range, or |(x, y, z)| (float64) when range < 0 ("absent");
//   - X_c = T · [x y z 1]ᵀ, uvw = K · X_c[0:3] (P = [K | 0]), u = uvw0/uvw2, v = uvw1/uvw2,
//     all in float64, NOT rounded;
//   - kept when depth X_c[2] > 0, 0 <= u < orig_w and 0 <= v < orig_h;
//   - input pixel col = min(floor(u·sx + left), W-1), row likewise (stretch or letterbox
//     geometry);
//   - collisions: the smallest range wins, the first point on ties;
//   - rvp_norm "nonempty_standardize": (value - mean) / std in float32 on filled pixels.
// Engine-only rule: points with any non-finite field (x, y, z, velocity, power, range), or
// one beyond kMaxRadarMagnitude, are dropped and counted, where the reference would
// propagate the NaN (or overflow float32 in the radar encoder's convolutions).
#pragma once

#include <span>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "engine/api/engine.h"
#include "engine/pre/preprocess_config.h"

namespace potamoi::engine::pre {

// No radar reports metres, m/s or dB near this; a finite value like 1e38 would overflow the
// radar encoder to inf/NaN and blank the answer, so such points are dropped as junk.
inline constexpr double kMaxRadarMagnitude = 1e6;

// InvalidArgument when K or T has a non-finite entry, K is singular or its bottom row is
// not [0, 0, k > 0], or T's bottom row is not [0, 0, 0, 1].
absl::Status ValidateCalibration(const Calibration& calibration);

// Builds a Calibration from flat row-major arrays: intrinsics of 9 values (K) or 12 values
// (a 3x4 projection [K | 0], fourth column zero), radar_to_camera of 16 values.
// InvalidArgument for any other length and for what ValidateCalibration rejects.
absl::StatusOr<Calibration> MakeCalibration(std::span<const double> intrinsics,
                                            std::span<const double> radar_to_camera);

struct RvpResult {
  std::vector<PreparedSample::ProjectedPoint> projected;  // kept points, original pixels
  int points_dropped = 0;  // non-finite, absurd, behind the camera or outside the image
};

class RvpBuilder {
 public:
  explicit RvpBuilder(const PreprocessConfig& config);

  // Writes the whole map (zeros included) to out [3, input_h, input_w] and fills *result
  // (its vectors are cleared and reused). `calibration` must have passed
  // ValidateCalibration. Thread-safe (const).
  void Build(std::span<const RadarPoint> points, const Calibration& calibration,
             const ResizeGeometry& geometry, float* out, RvpResult* result) const;

 private:
  PreprocessConfig config_;
};

}  // namespace potamoi::engine::pre
