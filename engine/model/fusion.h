// TextFusion: the interface of the per-stage text/sensor fusion modules, MHSCA (mhsca.h,
// the paper's agent attention) and MHCA (mhca.h, plain cross attention). Chosen by
// config mhsca.mode; the network calls them without knowing which.
#pragma once

#include <cstdint>
#include <memory>

#include "absl/status/statusor.h"
#include "engine/model/config.h"
#include "engine/model/module.h"

namespace potamoi::engine {

class TextFusion {
 public:
  virtual ~TextFusion() = default;
  // fused [B, C, H, W]; text [B, L, hidden] (ALBERT output, padded rows allowed); mask
  // [B, L]. Returns the new arena tensor [B, C, H, W] (tap "<mode><stage>").
  virtual Tensor Forward(const ForwardContext& ctx, const Tensor& fused, const Tensor& text,
                         const uint8_t* mask) const = 0;
  virtual uint64_t Macs(int h, int w, int l) const = 0;
};

// Builds the fusion of image stage `stage` (1..3) for cfg.mhsca.mode.
absl::StatusOr<std::unique_ptr<TextFusion>> BuildTextFusion(const ModelConfig& cfg,
                                                            const WeightFile& w, int stage);

}  // namespace potamoi::engine
