// Radar encoder, inference form (docs/model-format.md §4.2): stem conv3x3 s2 -> conv3x3 s2
// (ReLU each), then four stages of conv3x3 s1 -> conv1x1 -> conv3x3 s_i (ReLU each),
// s = (1, 2, 2, 2). Forward returns the four stage outputs (taps rad.stage{s}), which
// have the image encoder's stage shapes.
#pragma once

#include <array>

#include "absl/status/statusor.h"
#include "engine/model/config.h"
#include "engine/model/module.h"

namespace potamoi::engine {

class RadarEncoder {
 public:
  static absl::StatusOr<RadarEncoder> Build(const ModelConfig& cfg, const WeightFile& w);
  std::array<Tensor, 4> Forward(const ForwardContext& ctx, const Tensor& rvp) const;
  uint64_t Macs(int h, int w) const;

 private:
  std::array<Conv2d, 2> stem_;
  std::array<std::array<Conv2d, 3>, 4> stages_;
};

}  // namespace potamoi::engine
