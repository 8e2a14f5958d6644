#include "engine/model/model.h"

#include <chrono>
#include <exception>

#include "absl/strings/str_cat.h"
#include "engine/base/status_macros.h"
#include "engine/model/network.h"
#include "engine/weights/format.h"
#include "engine/weights/reader.h"

namespace potamoi::engine {

absl::StatusOr<std::unique_ptr<Network>> Network::Build(const ModelConfig& cfg,
                                                        const WeightFile& w) {
  auto net = std::make_unique<Network>();
  net->cfg = cfg;
  POTAMOI_ASSIGN_OR_RETURN(net->image, FastVit::Build(cfg, w));
  if (!cfg.vision_only) {
    POTAMOI_ASSIGN_OR_RETURN(RadarEncoder r, RadarEncoder::Build(cfg, w));
    net->radar = std::move(r);
    for (int j = 0; j < 3; ++j) {
      POTAMOI_ASSIGN_OR_RETURN(net->arw[j],
                               Arw::Build(w, kFusedStages[j], cfg.image.dims[kFusedStages[j]],
                                          cfg.radar.arw_channel_weights == "scaled_softmax"));
    }
  }
  POTAMOI_ASSIGN_OR_RETURN(net->text, Albert::Build(cfg, w));
  for (int j = 0; j < 3; ++j) {
    POTAMOI_ASSIGN_OR_RETURN(net->fusion[j], BuildTextFusion(cfg, w, kFusedStages[j]));
  }
  POTAMOI_ASSIGN_OR_RETURN(net->pan, Pan::Build(cfg, w));
  const std::array<int, 4> pc = net->pan.out_channels();
  for (int l = 0; l < 4; ++l) {
    POTAMOI_ASSIGN_OR_RETURN(net->rec[l], RecHead::Build(cfg, w, l, pc[l]));
  }
  POTAMOI_ASSIGN_OR_RETURN(net->res, ResHead::Build(cfg, w, pc));
  return net;
}

namespace {

// Parameters per top-level name prefix ("img", "rad", ...), from the tensors themselves.
uint64_t PrefixParams(const WeightFile& w, const std::string& prefix) {
  uint64_t n = 0;
  for (const auto& [name, e] : w.entries()) {
    if (e.dtype == weights::DType::kU8 || name.compare(0, prefix.size() + 1, prefix + ".") != 0)
      continue;
    uint64_t numel = 1;
    for (int64_t d : e.dims) numel *= d;
    n += numel;
  }
  return n;
}

}  // namespace

Model::Model() = default;
Model::~Model() = default;

absl::StatusOr<std::shared_ptr<const Model>> Model::Load(const std::string& path) {
  std::shared_ptr<Model> m(new Model());
  m->path_ = path;
  POTAMOI_ASSIGN_OR_RETURN(const std::unique_ptr<WeightFile> file, WeightFile::Open(path));
  const auto& meta = file->metadata();
  auto get = [&](const char* key) -> std::string {
    auto it = meta.find(key);
    return it == meta.end() ? std::string() : it->second;
  };
  m->name_ = get(weights::kMetaName);
  m->version_ = get(weights::kMetaVersion);
  if (!meta.count(weights::kMetaConfig))
    return absl::InvalidArgumentError(absl::StrCat(path, ": __metadata__ has no 'config'"));
  m->config_json_ =
      nlohmann::json::parse(get(weights::kMetaConfig), nullptr, /*allow_exceptions=*/false);
  if (m->config_json_.is_discarded())
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": __metadata__ 'config' is not valid JSON"));
  auto cfg = ParseModelConfig(m->config_json_);
  if (!cfg.ok())
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", cfg.status().message()));
  m->cfg_ = *std::move(cfg);
  if (m->name_.empty()) m->name_ = m->cfg_.name;
  auto net = Network::Build(m->cfg_, *file);
  if (!net.ok())
    return absl::Status(net.status().code(), absl::StrCat(path, ": ", net.status().message()));
  m->network_ = *std::move(net);
  if (file->Has(weights::kTokenizerTensor)) {
    POTAMOI_ASSIGN_OR_RETURN(std::span<const uint8_t> tokenizer,
                             file->Bytes(weights::kTokenizerTensor));
    m->tokenizer_model_.assign(tokenizer.begin(), tokenizer.end());
  }
  const absl::Status unused = file->CheckAllUsed();
  if (!unused.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": ", unused.message()));

  // Costs at the model's input size, batch 1, max_tokens tokens (the reference counter).
  const Network& n = *m->network_;
  const ModelConfig& c = m->cfg_;
  const int h = c.input_h, w = c.input_w, l = c.max_tokens;
  auto add = [&](const std::string& name, uint64_t macs) {
    m->module_stats_.push_back({name, PrefixParams(*file, name), macs});
  };
  add("img", n.image.Macs(h, w));
  if (n.radar) {
    add("rad", n.radar->Macs(h, w));
    uint64_t arw = 0;
    for (int j = 0; j < 3; ++j)
      arw += n.arw[j].Macs(h >> (2 + kFusedStages[j]), w >> (2 + kFusedStages[j]));
    add("arw", arw);
  }
  add("txt", n.text.Macs(l));
  uint64_t fusion = 0;
  for (int j = 0; j < 3; ++j)
    fusion += n.fusion[j]->Macs(h >> (2 + kFusedStages[j]), w >> (2 + kFusedStages[j]), l);
  add(c.mhsca.mode, fusion);
  add("pan", n.pan.Macs(h / 8, w / 8));
  uint64_t rec = 0;
  for (int lv = 0; lv < 4; ++lv) rec += n.rec[lv].Macs(h >> (3 + lv), w >> (3 + lv));
  add("rec", rec);
  add("res", n.res.Macs(h / 8, w / 8));
  return std::shared_ptr<const Model>(std::move(m));
}

uint64_t Model::total_parameters() const {
  uint64_t n = 0;
  for (const auto& s : module_stats_) n += s.parameters;
  return n;
}

uint64_t Model::total_macs() const {
  uint64_t n = 0;
  for (const auto& s : module_stats_) n += s.macs;
  return n;
}

// ---------------------------------------------------------------------------- Session

Session::Session(const Model& model, int max_batch, ThreadPool* pool)
    : model_(model), max_batch_(std::max(1, max_batch)), pool_(pool) {}

Session::~Session() = default;

namespace {

class Timer {
 public:
  Timer(std::vector<ModuleTiming>* out, std::string name)
      : out_(out), name_(std::move(name)), start_(std::chrono::steady_clock::now()) {}
  ~Timer() {
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_)
            .count();
    out_->push_back({std::move(name_), ms});
  }

 private:
  std::vector<ModuleTiming>* out_;
  std::string name_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace

absl::Status Session::EncodeText(const int32_t* ids, int n_tokens, float* out) {
  return EncodeTextBatch(1, ids, nullptr, n_tokens, out);
}

absl::Status Session::EncodeTextBatch(int batch, const int32_t* ids, const uint8_t* mask, int l_max,
                                      float* out) {
  const ModelConfig& c = model_.cfg();
  if (batch < 1 || batch > max_batch_)
    return absl::InvalidArgumentError(
        absl::StrCat("text batch ", batch, " outside [1, ", max_batch_, "]"));
  if (l_max < 1 || l_max > c.max_tokens)
    return absl::InvalidArgumentError(
        absl::StrCat("text length ", l_max, " outside [1, ", c.max_tokens, "]"));
  if (ids == nullptr || out == nullptr)
    return absl::InvalidArgumentError("EncodeText: null ids or output");
  for (int64_t i = 0; i < static_cast<int64_t>(batch) * l_max; ++i)
    if (ids[i] < 0 || ids[i] >= c.text.vocab_size)
      return absl::InvalidArgumentError(absl::StrCat("token id ", ids[i], " at position ", i,
                                                     " outside [0, ", c.text.vocab_size, ")"));
  timings_.clear();
  try {
    arena_.Reset();
    ForwardContext ctx{{pool_, &arena_}, &debug_hook_};
    {
      Timer t(&timings_, "txt");
      model_.network().text.Forward(ctx, batch, l_max, ids, mask, out);
    }
    ctx.Tap("txt.hidden", Tensor(out, {batch, l_max, c.text.hidden_size}));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("EncodeText: ", e.what()));
  }
  return absl::OkStatus();
}

absl::Status Session::Forward(int batch, const float* image, const float* rvp, const float* text,
                              const uint8_t* text_mask, int l_max, Outputs* out) {
  const ModelConfig& c = model_.cfg();
  if (batch < 1 || batch > max_batch_)
    return absl::InvalidArgumentError(
        absl::StrCat("batch ", batch, " outside [1, ", max_batch_, "]"));
  if (l_max < 1 || l_max > c.max_tokens)
    return absl::InvalidArgumentError(
        absl::StrCat("text length ", l_max, " outside [1, ", c.max_tokens, "]"));
  if (image == nullptr || text == nullptr || text_mask == nullptr || out == nullptr)
    return absl::InvalidArgumentError("Forward: null image, text, mask or output");
  if (c.vision_only && rvp != nullptr)
    return absl::InvalidArgumentError("Forward: radar map given to a vision-only model");
  if (!c.vision_only && rvp == nullptr)
    return absl::InvalidArgumentError("Forward: fusion model needs a radar map");
  for (int b = 0; b < batch; ++b) {
    bool any = false;
    for (int t = 0; t < l_max; ++t) any = any || text_mask[b * l_max + t] != 0;
    if (!any)
      return absl::InvalidArgumentError(
          absl::StrCat("Forward: sample ", b, " has no real text token"));
  }
  const Network& net = model_.network();
  const int64_t h = c.input_h, w = c.input_w;
  timings_.clear();
  try {
    arena_.Reset();
    ForwardContext ctx{{pool_, &arena_}, &debug_hook_};
    out->batch = batch;
    for (int lv = 0; lv < 4; ++lv)
      out->rec[lv] = ctx.Alloc({batch, model_.rec_channels(), h >> (3 + lv), w >> (3 + lv)});
    out->seg = ctx.Alloc({batch, c.res.num_classes, h, w});

    std::array<Tensor, 4> imgs;
    {
      Timer t(&timings_, "img");
      imgs = net.image.Forward(ctx, Tensor::View(image, {batch, 3, h, w}));
    }
    if (net.radar) {
      std::array<Tensor, 4> rads;
      {
        Timer t(&timings_, "rad");
        rads = net.radar->Forward(ctx, Tensor::View(rvp, {batch, 3, h, w}));
      }
      Timer t(&timings_, "arw");
      for (int j = 0; j < 3; ++j)
        net.arw[j].ForwardAdd(ctx, rads[kFusedStages[j]], imgs[kFusedStages[j]]);
    }
    for (int i : kFusedStages) ctx.Tap(absl::StrCat("fused", i), imgs[i]);
    const Tensor txt = Tensor::View(text, {batch, l_max, c.text.hidden_size});
    std::array<Tensor, 3> ts;
    {
      Timer t(&timings_, c.mhsca.mode);
      for (int j = 0; j < 3; ++j)
        ts[j] = net.fusion[j]->Forward(ctx, imgs[kFusedStages[j]], txt, text_mask);
    }
    std::array<Tensor, 4> ps;
    {
      Timer t(&timings_, "pan");
      ps = net.pan.Forward(ctx, ts[0], ts[1], ts[2]);
    }
    {
      Timer t(&timings_, "rec");
      for (int lv = 0; lv < 4; ++lv) net.rec[lv].Forward(ctx, ps[lv], out->rec[lv]);
    }
    {
      Timer t(&timings_, "res");
      net.res.Forward(ctx, ps[0], ps[1], ps[2], out->seg);
    }
    ctx.Tap("seg", out->seg);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("Forward: ", e.what()));
  }
  return absl::OkStatus();
}

}  // namespace potamoi::engine
