#include "engine/model/module.h"

#include "engine/base/status_macros.h"

namespace potamoi::engine {

absl::StatusOr<Conv2d> LoadConv(const WeightFile& w, const std::string& name, int cin, int cout,
                                int k, int stride, int groups, Activation act) {
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor wt, w.Float(name + ".weight", {cout, cin / groups, k, k}));
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor bt, w.Float(name + ".bias", {cout}));
  return Conv2d::Create({.in_channels = cin,
                         .out_channels = cout,
                         .kernel_h = k,
                         .kernel_w = k,
                         .stride_h = stride,
                         .stride_w = stride,
                         .pad_h = k / 2,
                         .pad_w = k / 2,
                         .groups = groups,
                         .act = act},
                        wt.data, bt.data);
}

absl::StatusOr<ConvTranspose2d> LoadConvTranspose(const WeightFile& w, const std::string& name,
                                                  int cin, int cout, int k) {
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor wt, w.Float(name + ".weight", {cin, cout, k, k}));
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor bt, w.Float(name + ".bias", {cout}));
  return ConvTranspose2d::Create(cin, cout, k, wt.data, bt.data);
}

absl::StatusOr<Linear> LoadLinear(const WeightFile& w, const std::string& name, int in, int out,
                                  Activation act) {
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor wt, w.Float(name + ".weight", {out, in}));
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor bt, w.Float(name + ".bias", {out}));
  return Linear::Create(in, out, wt.data, bt.data, act);
}

absl::StatusOr<Conv2d> LoadLinearAsConv(const WeightFile& w, const std::string& name, int in,
                                        int out, Activation act) {
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor wt, w.Float(name + ".weight", {out, in}));
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor bt, w.Float(name + ".bias", {out}));
  return Conv2d::Create({.in_channels = in, .out_channels = out, .act = act}, wt.data, bt.data);
}

absl::StatusOr<LayerNorm> LoadLayerNorm(const WeightFile& w, const std::string& name, int dim,
                                        float eps) {
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor g, w.Float(name + ".weight", {dim}));
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor b, w.Float(name + ".bias", {dim}));
  return LayerNorm::Create(dim, eps, g.data, b.data);
}

absl::StatusOr<std::vector<float>> LoadFloats(const WeightFile& w, const std::string& name,
                                              const Shape& shape) {
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor t, w.Float(name, shape));
  return std::vector<float>(t.data.begin(), t.data.end());
}

}  // namespace potamoi::engine
