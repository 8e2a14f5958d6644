// Shared plumbing of the network modules (internal to engine/model): the per-call
// ForwardContext and the weight loaders that check every tensor against the config.
//
// Memory discipline inside a forward pass (one Arena, LIFO): a module allocates the
// tensors it returns first, then opens an ArenaScope for its temporaries, so everything
// it did not return is released when it returns. Ops take their own scratch on top.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/ops/activation.h"
#include "engine/ops/conv2d.h"
#include "engine/ops/conv_transpose.h"
#include "engine/ops/layer_norm.h"
#include "engine/ops/linear.h"
#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"
#include "engine/weights/reader.h"

namespace potamoi::engine {

using TapFn = std::function<void(std::string_view name, const Tensor& tensor)>;

struct ForwardContext {
  OpContext op;                // pool + the session arena (activations and scratch)
  const TapFn* tap = nullptr;  // debug hook, may be null or empty

  Arena& arena() const { return *op.scratch; }
  Tensor Alloc(const Shape& shape) const { return Tensor::Alloc(*op.scratch, shape); }
  bool tapping() const { return tap != nullptr && static_cast<bool>(*tap); }
  void Tap(std::string_view name, const Tensor& t) const {
    if (tapping()) (*tap)(name, t);
  }
};

// Conv "<name>.weight" [cout, cin/groups, k, k] and "<name>.bias" [cout], padding k/2.
absl::StatusOr<Conv2d> LoadConv(const WeightFile& w, const std::string& name, int cin, int cout,
                                int k, int stride, int groups, Activation act);
// ConvTranspose2d "<name>.weight" [cin, cout, k, k], "<name>.bias" [cout], stride k.
absl::StatusOr<ConvTranspose2d> LoadConvTranspose(const WeightFile& w, const std::string& name,
                                                  int cin, int cout, int k);
// Linear "<name>.weight" [out, in], "<name>.bias" [out].
absl::StatusOr<Linear> LoadLinear(const WeightFile& w, const std::string& name, int in, int out,
                                  Activation act = Activation::kNone);
// A 1x1 Conv2d from Linear-shaped weights "<name>.weight" [out, in] (channel-major tokens).
absl::StatusOr<Conv2d> LoadLinearAsConv(const WeightFile& w, const std::string& name, int in,
                                        int out, Activation act = Activation::kNone);
absl::StatusOr<LayerNorm> LoadLayerNorm(const WeightFile& w, const std::string& name, int dim,
                                        float eps);
absl::StatusOr<std::vector<float>> LoadFloats(const WeightFile& w, const std::string& name,
                                              const Shape& shape);

// Conv2d output shape for an input shape (no validation).
inline Shape ConvOut(const Conv2d& c, const Shape& in) { return c.OutputShape(in); }

}  // namespace potamoi::engine
