// Lite Rep-PAN, option A (docs/model-format.md §4.6), on T2, T3, T4 (fusion outputs at
// strides 8, 16, 32) -> P2..P5 (strides 8..64). RepBlocks are chains of conv3x3 + ReLU.
// Convolutions write straight into the channel slices of the concatenation buffers
// (Tensor::ChannelSlice), so only T2/T3 are copied into theirs. Taps pan.p2 .. pan.p5.
#pragma once

#include <array>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/model/config.h"
#include "engine/model/module.h"

namespace potamoi::engine {

class Pan {
 public:
  static absl::StatusOr<Pan> Build(const ModelConfig& cfg, const WeightFile& w);
  std::array<Tensor, 4> Forward(const ForwardContext& ctx, const Tensor& t2, const Tensor& t3,
                                const Tensor& t4) const;
  uint64_t Macs(int h2, int w2) const;  // h2, w2: the stride-8 size
  std::array<int, 4> out_channels() const { return {cfg_.p2, cfg_.p3, cfg_.p4, cfg_.p5}; }

 private:
  // Runs a RepBlock chain from x into y (temporaries in the arena).
  void RunRep(const ForwardContext& ctx, const std::vector<Conv2d>& rep, const Tensor& x,
              const Tensor& y) const;
  static uint64_t RepMacs(const std::vector<Conv2d>& rep, Shape s);

  PanConfig cfg_;
  Conv2d r4_, r3_, down2_, down3_, down4_;
  ConvTranspose2d up4_, up3_;
  std::vector<Conv2d> n3_, p2_, p3_, p4_, p5_;
};

}  // namespace potamoi::engine
