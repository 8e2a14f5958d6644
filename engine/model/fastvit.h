// FastViT image encoder, inference form (docs/model-format.md §4.1): a stride-4 stem of
// three convs (3x3 s2, depthwise 3x3 s2, 1x1; GELU each) and four stages of
//   PatchEmbed (s >= 1): grouped KxK s2 conv (no activation) -> 1x1 conv + GELU
//   RepCPE (optional):   depthwise Kc x Kc conv (identity folded in)
//   blocks:  RepMixer  x <- dwconv_Km(x);                  x <- x + ConvFFN(x)
//            Attention x <- x + proj(MHSA(qkv(x)));        x <- x + ConvFFN(x)
// with ConvFFN = dw7x7 -> PointwiseMlp(fc1, GELU, fc2) accumulated into x. All folding
// (BN, branches, layer scales, the pre-attention BN) was done by the exporter.
//
// Forward returns the four stage outputs [B, C_s, H/4/2^s, W/4/2^s], allocated in the
// arena in stage order (taps img.stage{s}). Activations ping-pong between two buffers per
// stage; the attention block works in NCHW (tokens channel-major, no transposes).
#pragma once

#include <array>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/model/config.h"
#include "engine/model/module.h"
#include "engine/ops/pointwise_mlp.h"

namespace potamoi::engine {

class FastVit {
 public:
  static absl::StatusOr<FastVit> Build(const ModelConfig& cfg, const WeightFile& w);
  std::array<Tensor, 4> Forward(const ForwardContext& ctx, const Tensor& image) const;
  uint64_t Macs(int h, int w) const;  // batch 1

 private:
  struct Ffn {
    Conv2d dw;
    PointwiseMlp mlp;
  };
  struct Block {
    bool attention = false;
    Conv2d mixer;      // RepMixer
    Conv2d qkv, proj;  // attention: 1x1 convs with Linear weights
    int heads = 0, head_dim = 0;
    Ffn ffn;
  };
  struct Stage {
    bool has_down = false, has_cpe = false;
    Conv2d down_lk, down_pw, cpe;
    std::vector<Block> blocks;
    int channels = 0;
  };

  void RunFfn(const ForwardContext& ctx, const Ffn& f, const Tensor& x) const;
  void RunAttention(const ForwardContext& ctx, const Block& b, const Tensor& x) const;

  std::array<Conv2d, 3> stem_;
  std::array<Stage, 4> stages_;
};

}  // namespace potamoi::engine
