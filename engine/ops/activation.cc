#include "engine/ops/activation.h"

#include <Eigen/Core>
#include <unsupported/Eigen/SpecialFunctions>

#include "absl/strings/str_cat.h"

namespace potamoi::engine {

absl::StatusOr<Activation> ParseActivation(std::string_view name) {
  if (name == "none") return Activation::kNone;
  if (name == "relu") return Activation::kRelu;
  if (name == "gelu") return Activation::kGelu;
  if (name == "gelu_new" || name == "gelu_tanh") return Activation::kGeluTanh;
  if (name == "silu") return Activation::kSilu;
  if (name == "sigmoid") return Activation::kSigmoid;
  if (name == "tanh") return Activation::kTanh;
  return absl::InvalidArgumentError(absl::StrCat("unknown activation '", std::string(name), "'"));
}

std::string_view ActivationName(Activation act) {
  switch (act) {
    case Activation::kNone:
      return "none";
    case Activation::kRelu:
      return "relu";
    case Activation::kGelu:
      return "gelu";
    case Activation::kGeluTanh:
      return "gelu_new";
    case Activation::kSilu:
      return "silu";
    case Activation::kSigmoid:
      return "sigmoid";
    case Activation::kTanh:
      return "tanh";
  }
  return "?";
}

void BiasActivation(Activation act, float* x, int64_t n, float bias) {
  Eigen::Map<Eigen::ArrayXf> a(x, n);
  switch (act) {
    case Activation::kNone:
      if (bias != 0.0f) a += bias;
      break;
    case Activation::kRelu:
      a = (a + bias).max(0.0f);
      break;
    case Activation::kGelu: {
      constexpr float kInvSqrt2 = 0.70710678118654752f;
      if (bias != 0.0f) a += bias;
      a = 0.5f * a * (1.0f + (a * kInvSqrt2).erf());
      break;
    }
    case Activation::kGeluTanh: {
      constexpr float kC = 0.79788456080286536f;  // sqrt(2/pi)
      if (bias != 0.0f) a += bias;
      a = 0.5f * a * (1.0f + (kC * (a + 0.044715f * a.cube())).tanh());
      break;
    }
    case Activation::kSilu:
      if (bias != 0.0f) a += bias;
      a = a * a.logistic();
      break;
    case Activation::kSigmoid:
      a = (a + bias).logistic();
      break;
    case Activation::kTanh:
      a = (a + bias).tanh();
      break;
  }
}

void ApplyActivation(const OpContext& ctx, Activation act, const Tensor& x) {
  if (act == Activation::kNone) return;
  constexpr int64_t kGrain = 1 << 14;
  const int64_t n = x.numel(), chunks = (n + kGrain - 1) / kGrain;
  ParallelForRange(ctx.pool, chunks, [&](int64_t c0, int64_t c1, int) {
    const int64_t b = c0 * kGrain, e = std::min(n, c1 * kGrain);
    BiasActivation(act, x.data() + b, e - b);
  });
}

}  // namespace potamoi::engine
