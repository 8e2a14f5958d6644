#include "engine/model/config.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/string_view.h"
#include "engine/base/json_excerpt.h"
#include "engine/base/status_macros.h"

namespace potamoi::engine {
namespace {

using nlohmann::json;

// Reads the keys of one JSON object level, rejecting unknown and missing keys. Each Get*
// records the key as known; Finish() reports the rest.
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string prefix) : j_(j), prefix_(std::move(prefix)) {}

  absl::Status Start() const {
    if (!j_.is_object())
      return absl::InvalidArgumentError(absl::StrCat(
          "config key '", prefix_.empty() ? "<root>" : prefix_, "': expected an object"));
    return absl::OkStatus();
  }

  absl::StatusOr<const json*> Field(absl::string_view key) {
    known_.insert(std::string(key));
    auto it = j_.find(std::string(key));
    if (it == j_.end())
      return absl::InvalidArgumentError(absl::StrCat("missing config key '", Path(key), "'"));
    return &*it;
  }

  absl::Status Int(absl::string_view key, int* out) {
    POTAMOI_ASSIGN_OR_RETURN(const json* v, Field(key));
    POTAMOI_ASSIGN_OR_RETURN(*out, ToInt(key, *v, "int", *v));
    return absl::OkStatus();
  }
  absl::Status Float(absl::string_view key, float* out) {
    POTAMOI_ASSIGN_OR_RETURN(const json* v, Field(key));
    if (!v->is_number()) return TypeError(key, "float", *v);
    *out = v->get<float>();
    if (!std::isfinite(*out))
      return absl::InvalidArgumentError(absl::StrCat(
          "config key '", Path(key), "': ", JsonExcerpt(*v), " is not a finite float"));
    return absl::OkStatus();
  }
  // The Optional* readers leave *out as it is when the key is absent.
  absl::Status OptionalFloat(absl::string_view key, float* out) {
    return Absent(key) ? absl::OkStatus() : Float(key, out);
  }
  absl::Status OptionalString(absl::string_view key, std::string* out,
                              std::initializer_list<absl::string_view> allowed) {
    return Absent(key) ? absl::OkStatus() : String(key, out, allowed);
  }
  absl::Status Bool(absl::string_view key, bool* out) {
    POTAMOI_ASSIGN_OR_RETURN(const json* v, Field(key));
    if (!v->is_boolean()) return TypeError(key, "bool", *v);
    *out = v->get<bool>();
    return absl::OkStatus();
  }
  absl::Status String(absl::string_view key, std::string* out,
                      std::initializer_list<absl::string_view> allowed = {}) {
    POTAMOI_ASSIGN_OR_RETURN(const json* v, Field(key));
    if (!v->is_string()) return TypeError(key, "str", *v);
    *out = v->get<std::string>();
    if (allowed.size() > 0) {
      for (auto a : allowed)
        if (a == *out) return absl::OkStatus();
      return absl::InvalidArgumentError(
          absl::StrCat("config key '", Path(key), "': expected one of [",
                       absl::StrJoin(allowed, ", "), "], got '", *out, "'"));
    }
    return absl::OkStatus();
  }
  absl::Status IntList(absl::string_view key, std::vector<int>* out) {
    POTAMOI_ASSIGN_OR_RETURN(const json* v, Field(key));
    if (!v->is_array()) return TypeError(key, "list[int]", *v);
    out->clear();
    for (const auto& e : *v) {
      POTAMOI_ASSIGN_OR_RETURN(int i, ToInt(key, e, "list[int]", *v));
      out->push_back(i);
    }
    return absl::OkStatus();
  }
  template <size_t N>
  absl::Status FloatArray(absl::string_view key, std::array<float, N>* out) {
    POTAMOI_ASSIGN_OR_RETURN(const json* v, Field(key));
    if (!v->is_array()) return TypeError(key, "list[float]", *v);
    if (v->size() != N)
      return absl::InvalidArgumentError(
          absl::StrCat("config key '", Path(key), "': expected ", N, " entries, got ", v->size()));
    for (size_t i = 0; i < N; ++i) {
      if (!(*v)[i].is_number()) return TypeError(key, "list[float]", *v);
      // Converting a double beyond float's range is undefined; such a value is no float.
      const double d = (*v)[i].get<double>();
      if (!std::isfinite(d) || std::abs(d) > std::numeric_limits<float>::max()) {
        return absl::InvalidArgumentError(
            absl::StrCat("config key '", Path(key), "[", i, "]': not a finite float: ", d));
      }
      (*out)[i] = static_cast<float>(d);
    }
    return absl::OkStatus();
  }
  absl::StatusOr<ObjectReader> Object(absl::string_view key) {
    POTAMOI_ASSIGN_OR_RETURN(const json* v, Field(key));
    ObjectReader r(*v, Path(key) + ".");
    POTAMOI_RETURN_IF_ERROR(r.Start());
    return r;
  }

  // InvalidArgument listing the keys this level does not know.
  absl::Status Finish() const {
    std::vector<std::string> unknown;
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!known_.count(it.key())) unknown.push_back("'" + prefix_ + it.key() + "'");
    if (!unknown.empty())
      return absl::InvalidArgumentError(
          absl::StrCat("unknown config key(s) ", absl::StrJoin(unknown, ", "),
                       "; allowed at this level: [", absl::StrJoin(known_, ", "), "]"));
    return absl::OkStatus();
  }

 private:
  // Records the key as known; true when the object does not have it.
  bool Absent(absl::string_view key) {
    known_.insert(std::string(key));
    return !j_.contains(std::string(key));
  }
  std::string Path(absl::string_view key) const { return prefix_ + std::string(key); }
  // `e` as an int: TypeError (quoting `whole`) unless an integer, InvalidArgument outside
  // int's range (json's get<int> would wrap 4294967680 to 384).
  absl::StatusOr<int> ToInt(absl::string_view key, const json& e, absl::string_view type,
                            const json& whole) const {
    if (!e.is_number_integer()) return TypeError(key, type, whole);
    const bool fits = e.is_number_unsigned()
                          ? e.get<uint64_t>() <= uint64_t{std::numeric_limits<int>::max()}
                          : e.get<int64_t>() >= std::numeric_limits<int>::min() &&
                                e.get<int64_t>() <= std::numeric_limits<int>::max();
    if (!fits)
      return absl::InvalidArgumentError(
          absl::StrCat("config key '", Path(key), "': ", JsonExcerpt(e), " is out of range"));
    return static_cast<int>(e.get<int64_t>());
  }
  absl::Status TypeError(absl::string_view key, absl::string_view type, const json& v) const {
    return absl::InvalidArgumentError(
        absl::StrCat("config key '", Path(key), "': expected ", type, ", got ", JsonExcerpt(v)));
  }

  const json& j_;
  std::string prefix_;
  std::set<std::string> known_;
};

absl::Status Need(bool cond, absl::string_view msg) {
  return cond ? absl::OkStatus() : absl::InvalidArgumentError(msg);
}

// A prompt check's value under rec_head: a score factor in (0, 1] or a ratio in [0, 1].
absl::Status NeedFactor(absl::string_view key, float v) {
  return Need(v > 0 && v <= 1, absl::StrCat("config key 'rec_head.", key, "' must be in (0, 1]"));
}
absl::Status NeedRatio(absl::string_view key, float v) {
  return Need(v >= 0 && v <= 1, absl::StrCat("config key 'rec_head.", key, "' must be in [0, 1]"));
}

absl::Status ParseImage(ObjectReader& r, ImageEncoderConfig* c) {
  POTAMOI_RETURN_IF_ERROR(r.IntList("layers", &c->layers));
  POTAMOI_RETURN_IF_ERROR(r.IntList("dims", &c->dims));
  POTAMOI_RETURN_IF_ERROR(r.Float("mlp_ratio", &c->mlp_ratio));
  POTAMOI_ASSIGN_OR_RETURN(const json* mixers, r.Field("mixers"));
  if (!mixers->is_array())
    return absl::InvalidArgumentError("config key 'image_encoder.mixers': expected a list of str");
  c->mixers.clear();
  for (const auto& m : *mixers) {
    if (!m.is_string() || (m != "R" && m != "A"))
      return absl::InvalidArgumentError(absl::StrCat(
          "config key 'image_encoder.mixers': entries must be 'R' or 'A', got ", JsonExcerpt(m)));
    c->mixers.push_back(m.get<std::string>()[0]);
  }
  POTAMOI_ASSIGN_OR_RETURN(const json* cpe, r.Field("repcpe"));
  if (!cpe->is_array())
    return absl::InvalidArgumentError("config key 'image_encoder.repcpe': expected a list of bool");
  c->repcpe.clear();
  for (const auto& b : *cpe) {
    if (!b.is_boolean())
      return absl::InvalidArgumentError(absl::StrCat(
          "config key 'image_encoder.repcpe': expected a list of bool, got ", JsonExcerpt(*cpe)));
    c->repcpe.push_back(b.get<bool>());
  }
  POTAMOI_RETURN_IF_ERROR(r.Int("down_patch_size", &c->down_patch_size));
  POTAMOI_RETURN_IF_ERROR(r.Int("down_stride", &c->down_stride));
  POTAMOI_RETURN_IF_ERROR(r.Int("repmixer_kernel", &c->repmixer_kernel));
  POTAMOI_RETURN_IF_ERROR(r.Int("cpe_kernel", &c->cpe_kernel));
  POTAMOI_RETURN_IF_ERROR(r.Int("attn_head_dim", &c->attn_head_dim));
  POTAMOI_RETURN_IF_ERROR(r.Float("layer_scale_init", &c->layer_scale_init));
  return r.Finish();
}

absl::Status ParseText(ObjectReader& r, TextEncoderConfig* c) {
  POTAMOI_RETURN_IF_ERROR(r.Int("vocab_size", &c->vocab_size));
  POTAMOI_RETURN_IF_ERROR(r.Int("embedding_size", &c->embedding_size));
  POTAMOI_RETURN_IF_ERROR(r.Int("hidden_size", &c->hidden_size));
  POTAMOI_RETURN_IF_ERROR(r.Int("num_attention_heads", &c->num_attention_heads));
  POTAMOI_RETURN_IF_ERROR(r.Int("intermediate_size", &c->intermediate_size));
  POTAMOI_RETURN_IF_ERROR(r.Int("num_hidden_layers", &c->num_hidden_layers));
  POTAMOI_RETURN_IF_ERROR(r.Int("max_position_embeddings", &c->max_position_embeddings));
  POTAMOI_RETURN_IF_ERROR(r.Int("type_vocab_size", &c->type_vocab_size));
  POTAMOI_RETURN_IF_ERROR(r.Float("layer_norm_eps", &c->layer_norm_eps));
  POTAMOI_RETURN_IF_ERROR(r.String("hidden_act", &c->hidden_act, {"gelu_new"}));
  POTAMOI_RETURN_IF_ERROR(r.Bool("pooler", &c->pooler));
  return r.Finish();
}

absl::Status ParsePan(ObjectReader& r, PanConfig* c) {
  POTAMOI_RETURN_IF_ERROR(r.String("option", &c->option, {"A"}));
  const std::pair<const char*, int*> ints[] = {{"r4", &c->r4},
                                               {"n3", &c->n3},
                                               {"r3", &c->r3},
                                               {"p2", &c->p2},
                                               {"down2", &c->down2},
                                               {"p3", &c->p3},
                                               {"down3", &c->down3},
                                               {"p4", &c->p4},
                                               {"down4", &c->down4},
                                               {"p5", &c->p5},
                                               {"repblock_n", &c->repblock_n}};
  for (const auto& [k, p] : ints) POTAMOI_RETURN_IF_ERROR(r.Int(k, p));
  return r.Finish();
}

// Bounds on the sizes that no weight tensor's shape limits: a model file is input too,
// and a bad one must be refused at load rather than stall or exhaust memory per request.
constexpr int kMaxInputSide = 4096;
constexpr int kMaxTextLayers = 64;
constexpr int kMaxPooledSide = 64;  // MHSCA's agent grid and SPPM's bins (7 and 1-4 here)
constexpr int kMaxRegMax = 64;      // DFL bins per box side (16 in YOLOv8 and here)

absl::Status CheckConsistency(const ModelConfig& c) {
  const auto& ie = c.image;
  POTAMOI_RETURN_IF_ERROR(
      Need(c.input_h > 0 && c.input_w > 0 && c.input_h % 64 == 0 && c.input_w % 64 == 0 &&
               c.input_h <= kMaxInputSide && c.input_w <= kMaxInputSide,
           absl::StrCat("config key 'input_size': H and W must be positive multiples of 64 up to ",
                        kMaxInputSide, ", got ", c.input_h, "x", c.input_w)));
  for (auto [k, n] : {std::pair<const char*, size_t>{"layers", ie.layers.size()},
                      {"dims", ie.dims.size()},
                      {"mixers", ie.mixers.size()},
                      {"repcpe", ie.repcpe.size()}})
    POTAMOI_RETURN_IF_ERROR(Need(
        n == 4, absl::StrCat("config key 'image_encoder.", k, "': expected 4 entries, got ", n)));
  for (int s = 0; s < 4; ++s) {
    POTAMOI_RETURN_IF_ERROR(Need(ie.dims[s] > 0 && ie.layers[s] >= 0,
                                 "config key 'image_encoder.dims/layers': must be positive"));
    if (ie.mixers[s] == 'A')
      POTAMOI_RETURN_IF_ERROR(Need(ie.attn_head_dim > 0 && ie.dims[s] % ie.attn_head_dim == 0,
                                   "image_encoder dims must be multiples of attn_head_dim"));
    if (s > 0)
      POTAMOI_RETURN_IF_ERROR(
          Need(ie.dims[s] % ie.dims[s - 1] == 0,
               "image_encoder.dims[s] must be a multiple of dims[s-1] (grouped PatchEmbed)"));
  }
  POTAMOI_RETURN_IF_ERROR(
      Need(ie.down_stride == 2, "config key 'image_encoder.down_stride': only 2 is supported"));
  for (int k : {ie.down_patch_size, ie.repmixer_kernel, ie.cpe_kernel})
    POTAMOI_RETURN_IF_ERROR(Need(k > 0 && k % 2 == 1, "image_encoder kernel sizes must be odd"));
  POTAMOI_RETURN_IF_ERROR(
      Need(ie.down_patch_size >= 3, "config key 'image_encoder.down_patch_size' must be >= 3"));
  POTAMOI_RETURN_IF_ERROR(Need(ie.mlp_ratio > 0 && ie.mlp_ratio <= 16,
                               "config key 'image_encoder.mlp_ratio' must be in (0, 16]"));
  {  // checked even for vision_only models, as the reference does
    POTAMOI_RETURN_IF_ERROR(Need(c.radar.stem_dims.size() == 2,
                                 "config key 'radar_encoder.stem_dims': expected 2 entries"));
    POTAMOI_RETURN_IF_ERROR(
        Need(c.radar.dims == ie.dims,
             "config key 'radar_encoder.dims' must equal image_encoder.dims (fusion by add)"));
    POTAMOI_RETURN_IF_ERROR(
        Need(c.radar.strides == std::vector<int>{1, 2, 2, 2},
             "config key 'radar_encoder.strides': only [1, 2, 2, 2] is supported"));
  }
  const auto& te = c.text;
  POTAMOI_RETURN_IF_ERROR(Need(te.vocab_size > 0 && te.embedding_size > 0 && te.hidden_size > 0 &&
                                   te.num_attention_heads > 0 && te.intermediate_size > 0 &&
                                   te.num_hidden_layers >= 0,
                               "text_encoder sizes must be positive"));
  // ALBERT shares one layer's weights across all of them, so no tensor shape bounds this.
  POTAMOI_RETURN_IF_ERROR(Need(te.num_hidden_layers <= kMaxTextLayers,
                               absl::StrCat("config key 'text_encoder.num_hidden_layers' must be "
                                            "at most ",
                                            kMaxTextLayers)));
  POTAMOI_RETURN_IF_ERROR(
      Need(te.layer_norm_eps > 0, "config key 'text_encoder.layer_norm_eps' must be positive"));
  POTAMOI_RETURN_IF_ERROR(Need(te.hidden_size % te.num_attention_heads == 0,
                               "text_encoder.hidden_size must divide by heads"));
  POTAMOI_RETURN_IF_ERROR(Need(c.max_tokens >= 2 && te.max_position_embeddings >= c.max_tokens,
                               "text_encoder.max_position_embeddings < max_tokens"));
  POTAMOI_RETURN_IF_ERROR(
      Need(c.mhsca.heads.size() == 3, "config key 'mhsca.heads': expected 3 entries"));
  for (int i = 0; i < 3; ++i)
    POTAMOI_RETURN_IF_ERROR(
        Need(c.mhsca.heads[i] > 0 && ie.dims[i + 1] % c.mhsca.heads[i] == 0,
             absl::StrCat("mhsca.heads[", i, "] must divide image_encoder.dims[", i + 1, "]")));
  POTAMOI_RETURN_IF_ERROR(
      Need(c.mhsca.agent_size > 0 && c.mhsca.agent_size <= kMaxPooledSide,
           absl::StrCat("config key 'mhsca.agent_size' must be in [1, ", kMaxPooledSide, "]")));
  POTAMOI_RETURN_IF_ERROR(Need(c.pan.repblock_n >= 1, "config key 'pan.repblock_n' must be >= 1"));
  POTAMOI_RETURN_IF_ERROR(Need(c.rec.reg_max > 0 && c.rec.nc > 0 && c.rec.c2 > 0 && c.rec.c3 > 0,
                               "rec_head sizes must be positive"));
  // No tensor has reg_max as a dimension, only 4 * reg_max: a huge value could wrap that
  // product onto the file's shape and pass every shape check.
  POTAMOI_RETURN_IF_ERROR(
      Need(c.rec.reg_max <= kMaxRegMax,
           absl::StrCat("config key 'rec_head.reg_max' must be in [1, ", kMaxRegMax, "]")));
  POTAMOI_RETURN_IF_ERROR(Need(c.rec.nms_iou_threshold > 0 && c.rec.nms_iou_threshold <= 1,
                               "config key 'rec_head.nms_iou_threshold' must be in (0, 1]"));
  POTAMOI_RETURN_IF_ERROR(Need(c.rec.score_threshold > 0 && c.rec.score_threshold < 1,
                               "config key 'rec_head.score_threshold' must be in (0, 1)"));
  POTAMOI_RETURN_IF_ERROR(NeedFactor("nested_factor", c.rec.nested.factor));
  POTAMOI_RETURN_IF_ERROR(NeedRatio("nested_cover", c.rec.nested.cover));
  POTAMOI_RETURN_IF_ERROR(NeedRatio("nested_area_ratio", c.rec.nested.area_ratio));
  POTAMOI_RETURN_IF_ERROR(NeedRatio("nested_score_ratio", c.rec.nested.score_ratio));
  const post::RadarCheckParams& rc = c.rec.radar_check;
  POTAMOI_RETURN_IF_ERROR(NeedFactor("radar_mismatch_factor", rc.mismatch_factor));
  POTAMOI_RETURN_IF_ERROR(
      Need(rc.velocity_tolerance_mps >= 0 && rc.velocity_tolerance_mps <= 100,
           "config key 'rec_head.radar_velocity_tolerance_mps' must be in [0, 100]"));
  POTAMOI_RETURN_IF_ERROR(NeedFactor("radar_order_factor", rc.order_factor));
  POTAMOI_RETURN_IF_ERROR(NeedRatio("radar_order_candidate_ratio", rc.order_candidate_ratio));
  POTAMOI_RETURN_IF_ERROR(NeedFactor("radar_slow_factor", rc.slow_factor));
  POTAMOI_RETURN_IF_ERROR(
      Need(rc.crossing_max_radial_mps >= 0 && rc.crossing_max_radial_mps <= 100,
           "config key 'rec_head.radar_crossing_max_radial_mps' must be in [0, 100]"));
  const post::PositionCheckParams& pc = c.rec.position_check;
  POTAMOI_RETURN_IF_ERROR(NeedFactor("position_mismatch_factor", pc.mismatch_factor));
  POTAMOI_RETURN_IF_ERROR(NeedFactor("position_order_factor", pc.order_factor));
  POTAMOI_RETURN_IF_ERROR(NeedRatio("position_order_candidate_ratio", pc.order_candidate_ratio));
  const post::ColorCheckParams& cc = c.rec.color_check;
  POTAMOI_RETURN_IF_ERROR(NeedFactor("color_mismatch_factor", cc.mismatch_factor));
  POTAMOI_RETURN_IF_ERROR(NeedRatio("color_share_ratio", cc.share_ratio));
  POTAMOI_RETURN_IF_ERROR(NeedRatio("color_min_share", cc.min_share));
  POTAMOI_RETURN_IF_ERROR(NeedRatio("color_candidate_ratio", cc.candidate_ratio));
  POTAMOI_RETURN_IF_ERROR(NeedFactor("count_beyond_factor", c.rec.count_check.beyond_factor));
  const auto& rh = c.res;
  POTAMOI_RETURN_IF_ERROR(Need(rh.arm_out_chs.size() == 3 && rh.seg_head_inter_chs.size() == 3,
                               "res_head lists need 3 entries"));
  POTAMOI_RETURN_IF_ERROR(
      Need(!rh.cm_bins.empty(), "config key 'res_head.cm_bins' must not be empty"));
  for (int b : rh.cm_bins)
    POTAMOI_RETURN_IF_ERROR(
        Need(b > 0 && b <= kMaxPooledSide,
             absl::StrCat("res_head.cm_bins entries must be in [1, ", kMaxPooledSide, "]")));
  POTAMOI_RETURN_IF_ERROR(
      Need(rh.num_classes > 0 && rh.cm_out_ch > 0, "res_head sizes must be positive"));
  // The mask decode keeps a pixel's class in a byte.
  POTAMOI_RETURN_IF_ERROR(Need(rh.num_classes <= 255, "res_head.num_classes must be at most 255"));
  POTAMOI_RETURN_IF_ERROR(Need(rh.mask_threshold > 0 && rh.mask_threshold < 1,
                               "config key 'res_head.mask_threshold' must be in (0, 1)"));
  POTAMOI_RETURN_IF_ERROR(
      Need(rh.num_classes == 2 || rh.mask_threshold == 0.5f,
           "config key 'res_head.mask_threshold' needs res_head.num_classes 2 (else argmax)"));
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<ModelConfig> ParseModelConfig(const nlohmann::json& j) {
  ModelConfig c;
  ObjectReader r(j, "");
  POTAMOI_RETURN_IF_ERROR(r.Start());
  POTAMOI_RETURN_IF_ERROR(r.String("name", &c.name));
  std::vector<int> input;
  POTAMOI_RETURN_IF_ERROR(r.IntList("input_size", &input));
  if (input.size() != 2)
    return absl::InvalidArgumentError("config key 'input_size': expected [H, W]");
  c.input_h = input[0];
  c.input_w = input[1];
  POTAMOI_RETURN_IF_ERROR(r.String("resize", &c.resize, {"stretch", "letterbox"}));
  POTAMOI_RETURN_IF_ERROR(r.FloatArray("image_mean", &c.image_mean));
  POTAMOI_RETURN_IF_ERROR(r.FloatArray("image_std", &c.image_std));
  {
    POTAMOI_ASSIGN_OR_RETURN(ObjectReader o, r.Object("rvp_norm"));
    POTAMOI_RETURN_IF_ERROR(o.String("mode", &c.rvp_norm_mode, {"none", "nonempty_standardize"}));
    POTAMOI_RETURN_IF_ERROR(o.FloatArray("mean", &c.rvp_mean));
    POTAMOI_RETURN_IF_ERROR(o.FloatArray("std", &c.rvp_std));
    POTAMOI_RETURN_IF_ERROR(o.Finish());
  }
  POTAMOI_RETURN_IF_ERROR(r.Int("max_tokens", &c.max_tokens));
  POTAMOI_RETURN_IF_ERROR(r.Bool("vision_only", &c.vision_only));
  {
    POTAMOI_ASSIGN_OR_RETURN(ObjectReader o, r.Object("image_encoder"));
    POTAMOI_RETURN_IF_ERROR(ParseImage(o, &c.image));
  }
  {
    POTAMOI_ASSIGN_OR_RETURN(ObjectReader o, r.Object("radar_encoder"));
    POTAMOI_RETURN_IF_ERROR(o.IntList("stem_dims", &c.radar.stem_dims));
    POTAMOI_RETURN_IF_ERROR(o.IntList("dims", &c.radar.dims));
    POTAMOI_RETURN_IF_ERROR(o.IntList("strides", &c.radar.strides));
    POTAMOI_RETURN_IF_ERROR(o.OptionalString("arw_channel_weights", &c.radar.arw_channel_weights,
                                             {"softmax", "scaled_softmax"}));
    POTAMOI_RETURN_IF_ERROR(o.Finish());
  }
  {
    POTAMOI_ASSIGN_OR_RETURN(ObjectReader o, r.Object("text_encoder"));
    POTAMOI_RETURN_IF_ERROR(ParseText(o, &c.text));
  }
  {
    POTAMOI_ASSIGN_OR_RETURN(ObjectReader o, r.Object("mhsca"));
    POTAMOI_RETURN_IF_ERROR(o.String("mode", &c.mhsca.mode, {"mhsca", "mhca"}));
    POTAMOI_RETURN_IF_ERROR(o.IntList("heads", &c.mhsca.heads));
    POTAMOI_RETURN_IF_ERROR(o.Int("agent_size", &c.mhsca.agent_size));
    POTAMOI_RETURN_IF_ERROR(o.Finish());
  }
  {
    POTAMOI_ASSIGN_OR_RETURN(ObjectReader o, r.Object("pan"));
    POTAMOI_RETURN_IF_ERROR(ParsePan(o, &c.pan));
  }
  {
    POTAMOI_ASSIGN_OR_RETURN(ObjectReader o, r.Object("rec_head"));
    POTAMOI_RETURN_IF_ERROR(o.Int("reg_max", &c.rec.reg_max));
    POTAMOI_RETURN_IF_ERROR(o.Int("nc", &c.rec.nc));
    POTAMOI_RETURN_IF_ERROR(o.Int("c2", &c.rec.c2));
    POTAMOI_RETURN_IF_ERROR(o.Int("c3", &c.rec.c3));
    POTAMOI_RETURN_IF_ERROR(o.Float("box_bias_init", &c.rec.box_bias_init));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("nms_iou_threshold", &c.rec.nms_iou_threshold));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("score_threshold", &c.rec.score_threshold));
    post::NestedSuppression& ns = c.rec.nested;
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("nested_factor", &ns.factor));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("nested_cover", &ns.cover));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("nested_area_ratio", &ns.area_ratio));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("nested_score_ratio", &ns.score_ratio));
    post::RadarCheckParams& rc = c.rec.radar_check;
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("radar_mismatch_factor", &rc.mismatch_factor));
    POTAMOI_RETURN_IF_ERROR(
        o.OptionalFloat("radar_velocity_tolerance_mps", &rc.velocity_tolerance_mps));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("radar_order_factor", &rc.order_factor));
    POTAMOI_RETURN_IF_ERROR(
        o.OptionalFloat("radar_order_candidate_ratio", &rc.order_candidate_ratio));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("radar_slow_factor", &rc.slow_factor));
    POTAMOI_RETURN_IF_ERROR(
        o.OptionalFloat("radar_crossing_max_radial_mps", &rc.crossing_max_radial_mps));
    post::PositionCheckParams& pc = c.rec.position_check;
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("position_mismatch_factor", &pc.mismatch_factor));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("position_order_factor", &pc.order_factor));
    POTAMOI_RETURN_IF_ERROR(
        o.OptionalFloat("position_order_candidate_ratio", &pc.order_candidate_ratio));
    post::ColorCheckParams& cc = c.rec.color_check;
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("color_mismatch_factor", &cc.mismatch_factor));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("color_share_ratio", &cc.share_ratio));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("color_min_share", &cc.min_share));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("color_candidate_ratio", &cc.candidate_ratio));
    POTAMOI_RETURN_IF_ERROR(
        o.OptionalFloat("count_beyond_factor", &c.rec.count_check.beyond_factor));
    POTAMOI_RETURN_IF_ERROR(o.Finish());
  }
  {
    POTAMOI_ASSIGN_OR_RETURN(ObjectReader o, r.Object("res_head"));
    POTAMOI_RETURN_IF_ERROR(o.Int("cm_out_ch", &c.res.cm_out_ch));
    POTAMOI_RETURN_IF_ERROR(o.IntList("cm_bins", &c.res.cm_bins));
    POTAMOI_RETURN_IF_ERROR(o.IntList("arm_out_chs", &c.res.arm_out_chs));
    POTAMOI_RETURN_IF_ERROR(o.IntList("seg_head_inter_chs", &c.res.seg_head_inter_chs));
    POTAMOI_RETURN_IF_ERROR(o.Int("num_classes", &c.res.num_classes));
    POTAMOI_RETURN_IF_ERROR(o.OptionalFloat("mask_threshold", &c.res.mask_threshold));
    POTAMOI_RETURN_IF_ERROR(o.Finish());
  }
  POTAMOI_RETURN_IF_ERROR(r.Finish());
  POTAMOI_RETURN_IF_ERROR(CheckConsistency(c));
  return c;
}

absl::StatusOr<ModelConfig> ParseModelConfig(const std::string& json_text) {
  json j = json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError("model config: not valid JSON");
  return ParseModelConfig(j);
}

}  // namespace potamoi::engine
