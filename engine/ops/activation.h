// Elementwise activations, applied in place. GELU is the exact erf form
// (F.gelu); kGeluTanh is gelu_new / gelu(approximate="tanh"):
//   0.5 x (1 + tanh(sqrt(2/pi) (x + 0.044715 x^3))).
// Vectorised with Eigen's packet math (Eigen's erf/tanh/logistic approximations are
// accurate to a few float ulps; see tests/engine/ops_conformance_test.cc).
//
//   ApplyActivation(Activation::kGelu, data, n);       // one thread
//   ApplyActivation(ctx, Activation::kSilu, tensor);   // split over the pool
//   BiasActivation(Activation::kRelu, data, n, bias);  // data = act(data + bias)
#pragma once

#include <cstdint>
#include <string_view>

#include "absl/status/statusor.h"
#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

enum class Activation { kNone, kRelu, kGelu, kGeluTanh, kSilu, kSigmoid, kTanh };

// "none", "relu", "gelu", "gelu_new" (= "gelu_tanh"), "silu", "sigmoid", "tanh";
// InvalidArgument otherwise.
absl::StatusOr<Activation> ParseActivation(std::string_view name);
std::string_view ActivationName(Activation act);

// x[i] = act(x[i] + bias), one thread. bias = 0 gives the plain activation.
void BiasActivation(Activation act, float* x, int64_t n, float bias = 0.0f);
inline void ApplyActivation(Activation act, float* x, int64_t n) {
  BiasActivation(act, x, n, 0.0f);
}
// In place over the whole tensor, split over ctx.pool.
void ApplyActivation(const OpContext& ctx, Activation act, const Tensor& x);

}  // namespace potamoi::engine
