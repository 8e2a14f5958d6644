// Preprocessing settings of a model (its config JSON: input_size, resize, image_mean,
// image_std, rvp_norm) and the geometry that maps original pixels to model-input pixels.
//
//   POTAMOI_ASSIGN_OR_RETURN(PreprocessConfig pc, PreprocessConfigFromJson(model.config()));
//   ResizeGeometry g = ComputeGeometry(pc, /*orig_w=*/1920, /*orig_h=*/1080);
//   // input_x = orig_x * g.scale_x + g.pad_x   (and the inverse in post/)
//
// Mirrors tools/reference/potamoi_ref/preprocess.py (Geometry, normalize_image, build_rvp).
// Means and standard deviations are kept as the JSON's doubles; the normalisation rounds
// them to float32 as the reference does.
#pragma once

#include <array>

#include "absl/status/statusor.h"
#include "nlohmann/json.hpp"

namespace potamoi::engine::pre {

enum class ResizeMode { kStretch, kLetterbox };

struct PreprocessConfig {
  int input_h = 0, input_w = 0;
  ResizeMode resize = ResizeMode::kStretch;
  std::array<double, 3> image_mean{0.485, 0.456, 0.406};  // RGB, on [0, 1] pixels
  std::array<double, 3> image_std{0.229, 0.224, 0.225};
  bool rvp_standardize = false;  // rvp_norm.mode == "nonempty_standardize"
  std::array<double, 3> rvp_mean{0, 0, 0}, rvp_std{1, 1, 1};  // range, velocity, power
};

// InvalidArgument naming the key when a key is missing or ill-typed, a size is not
// positive, or a std is not positive and finite.
absl::StatusOr<PreprocessConfig> PreprocessConfigFromJson(const nlohmann::json& config);

// How an original image of orig_w x orig_h sits in the model input.
struct ResizeGeometry {
  int orig_w = 0, orig_h = 0;
  int input_w = 0, input_h = 0;
  // Size of the resized image inside the input (= input size for stretch).
  int content_w = 0, content_h = 0;
  // Left/top padding in input pixels (0 for stretch).
  int pad_x = 0, pad_y = 0;
  // Input pixels per original pixel: input / orig (stretch), or the letterbox ratio
  // min(input_h / orig_h, input_w / orig_w) on both axes.
  double scale_x = 1, scale_y = 1;
};

ResizeGeometry ComputeGeometry(const PreprocessConfig& config, int orig_w, int orig_h);

}  // namespace potamoi::engine::pre
