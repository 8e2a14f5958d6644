#include "engine/pre/preprocess_config.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "engine/base/json_excerpt.h"

namespace potamoi::engine::pre {
namespace {

constexpr double kMinStd = 1e-6, kMaxNorm = 1e6;

absl::Status Triple(const nlohmann::json& j, const std::string& key, bool positive,
                    std::array<double, 3>* out) {
  if (!j.is_array() || j.size() != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("config key '", key, "': expected 3 numbers, got ", JsonExcerpt(j)));
  }
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) {
      return absl::InvalidArgumentError(
          absl::StrCat("config key '", key, "[", i, "]': expected a number"));
    }
    // Used as floats on pixels and radar values: a std that rounds to 0 or a mean near
    // float's limit would make every input inf or NaN, and every answer empty.
    const double v = j[i].get<double>();
    const bool in_range = positive ? v >= kMinStd && v <= kMaxNorm : std::abs(v) <= kMaxNorm;
    if (!std::isfinite(v) || !in_range) {
      return absl::InvalidArgumentError(
          absl::StrCat("config key '", key, "[", i, "]': expected a number in ",
                       positive ? "[1e-06, 1e+06]" : "[-1e+06, 1e+06]", ", got ", v));
    }
    (*out)[i] = v;
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<PreprocessConfig> PreprocessConfigFromJson(const nlohmann::json& c) {
  PreprocessConfig pc;
  if (!c.is_object()) return absl::InvalidArgumentError("config: expected a JSON object");
  const auto size = c.find("input_size");
  if (size == c.end() || !size->is_array() || size->size() != 2 ||
      !(*size)[0].is_number_integer() || !(*size)[1].is_number_integer() ||
      (*size)[0].get<int>() <= 0 || (*size)[1].get<int>() <= 0) {
    return absl::InvalidArgumentError("config key 'input_size': expected [H, W] positive integers");
  }
  pc.input_h = (*size)[0].get<int>();
  pc.input_w = (*size)[1].get<int>();
  const std::string resize = c.value("resize", std::string("stretch"));
  if (resize == "stretch") {
    pc.resize = ResizeMode::kStretch;
  } else if (resize == "letterbox") {
    pc.resize = ResizeMode::kLetterbox;
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("config key 'resize': expected 'stretch' or 'letterbox', got '", resize, "'"));
  }
  if (auto it = c.find("image_mean"); it != c.end()) {
    if (auto s = Triple(*it, "image_mean", false, &pc.image_mean); !s.ok()) return s;
  }
  if (auto it = c.find("image_std"); it != c.end()) {
    if (auto s = Triple(*it, "image_std", true, &pc.image_std); !s.ok()) return s;
  }
  if (auto it = c.find("rvp_norm"); it != c.end()) {
    if (!it->is_object())
      return absl::InvalidArgumentError("config key 'rvp_norm': expected an object");
    const std::string mode = it->value("mode", std::string("none"));
    if (mode != "none" && mode != "nonempty_standardize") {
      return absl::InvalidArgumentError(absl::StrCat(
          "config key 'rvp_norm.mode': expected 'none' or 'nonempty_standardize', got '", mode,
          "'"));
    }
    pc.rvp_standardize = mode == "nonempty_standardize";
    if (auto m = it->find("mean"); m != it->end()) {
      if (auto s = Triple(*m, "rvp_norm.mean", false, &pc.rvp_mean); !s.ok()) return s;
    }
    if (auto m = it->find("std"); m != it->end()) {
      if (auto s = Triple(*m, "rvp_norm.std", pc.rvp_standardize, &pc.rvp_std); !s.ok()) return s;
    }
  }
  return pc;
}

ResizeGeometry ComputeGeometry(const PreprocessConfig& config, int orig_w, int orig_h) {
  // Mirrors preprocess.Geometry (Python floats are doubles; round() is half-to-even).
  ResizeGeometry g;
  g.orig_w = orig_w;
  g.orig_h = orig_h;
  g.input_w = config.input_w;
  g.input_h = config.input_h;
  if (config.resize == ResizeMode::kStretch) {
    g.content_w = g.input_w;
    g.content_h = g.input_h;
    g.scale_x = static_cast<double>(g.input_w) / orig_w;
    g.scale_y = static_cast<double>(g.input_h) / orig_h;
  } else {
    const double r =
        std::min(static_cast<double>(g.input_h) / orig_h, static_cast<double>(g.input_w) / orig_w);
    g.scale_x = g.scale_y = r;
    g.content_w = std::clamp(static_cast<int>(std::nearbyint(orig_w * r)), 1, g.input_w);
    g.content_h = std::clamp(static_cast<int>(std::nearbyint(orig_h * r)), 1, g.input_h);
    g.pad_x = (g.input_w - g.content_w) / 2;
    g.pad_y = (g.input_h - g.content_h) / 2;
  }
  return g;
}

}  // namespace potamoi::engine::pre
