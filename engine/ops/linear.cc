#include "engine/ops/linear.h"

#include "absl/strings/str_cat.h"
#include "engine/base/check.h"
#include "engine/ops/gemm.h"

namespace potamoi::engine {

absl::StatusOr<Linear> Linear::Create(int in_features, int out_features,
                                      std::span<const float> weight, std::span<const float> bias,
                                      Activation act) {
  if (in_features <= 0 || out_features <= 0)
    return absl::InvalidArgumentError("linear: sizes must be positive");
  if (weight.size() != static_cast<size_t>(in_features) * out_features)
    return absl::InvalidArgumentError(
        absl::StrCat("linear: weight has ", weight.size(), " values, expected ",
                     static_cast<int64_t>(in_features) * out_features));
  if (!bias.empty() && bias.size() != static_cast<size_t>(out_features))
    return absl::InvalidArgumentError(
        absl::StrCat("linear: bias has ", bias.size(), " values, expected ", out_features));
  Linear l;
  l.in_ = in_features;
  l.out_ = out_features;
  l.act_ = act;
  l.weight_.assign(weight.begin(), weight.end());
  l.has_bias_ = !bias.empty();
  l.bias_ = l.has_bias_ ? std::vector<float>(bias.begin(), bias.end())
                        : std::vector<float>(out_features, 0.0f);
  return l;
}

absl::StatusOr<Linear> Linear::Stack(std::span<const Linear* const> parts) {
  if (parts.empty()) return absl::InvalidArgumentError("linear stack: no parts");
  Linear l;
  l.in_ = parts[0]->in_;
  l.act_ = parts[0]->act_;
  for (const Linear* p : parts) {
    if (p->in_ != l.in_ || p->act_ != l.act_)
      return absl::InvalidArgumentError("linear stack: parts differ in input size or activation");
    l.out_ += p->out_;
    l.weight_.insert(l.weight_.end(), p->weight_.begin(), p->weight_.end());
    l.bias_.insert(l.bias_.end(), p->bias_.begin(), p->bias_.end());
    l.has_bias_ = l.has_bias_ || p->has_bias_;
  }
  return l;
}

absl::Status Linear::CheckInput(const Shape& in) const {
  if (in.rank() < 1 || in[in.rank() - 1] != in_)
    return absl::InvalidArgumentError(
        absl::StrCat("linear: expected input [..., ", in_, "], got ", in.ToString()));
  return absl::OkStatus();
}

void Linear::Run(const OpContext& ctx, const Tensor& x, const Tensor& y, bool accumulate) const {
  POTAMOI_DCHECK(CheckInput(x.shape()).ok());
  POTAMOI_DCHECK(y.shape() == OutputShape(x.shape()));
  Run(ctx, x.numel() / in_, x.data(), in_, y.data(), out_, accumulate);
}

void Linear::Run(const OpContext& ctx, int64_t rows, const float* x, int64_t ldx, float* y,
                 int64_t ldy, bool accumulate) const {
  POTAMOI_DCHECK(!accumulate || act_ == Activation::kNone);
  // Column-major view: Y^T[out, rows] = W[out, in] * X^T[in, rows]; W row-major = (col-major
  // [in, out])^T.
  Gemm(ctx.pool, true, false, out_, rows, in_, weight_.data(), in_, x, ldx, y, ldy, accumulate,
       [&](int64_t m0, int64_t m1, int64_t n0, int64_t n1) {
         for (int64_t r = n0; r < n1; ++r) {
           float* p = y + r * ldy;
           for (int64_t m = m0; m < m1; ++m) p[m] += bias_[m];
           ApplyActivation(act_, p + m0, m1 - m0);
         }
       });
}

}  // namespace potamoi::engine
