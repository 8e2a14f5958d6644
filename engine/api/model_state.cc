#include "engine/api/model_state.h"

#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "engine/model/model.h"

namespace potamoi::engine::internal {
namespace {

// The index of live states. Entries are weak: a state unregisters itself when it dies.
class StateIndex {
 public:
  void Add(const Model* model, const std::shared_ptr<ModelState>& state) {
    absl::MutexLock lock(&mu_);
    states_[model] = state;
  }
  void Remove(const Model* model, const ModelState* state) {
    absl::MutexLock lock(&mu_);
    auto it = states_.find(model);
    // Only our own entry: a newer state may have taken the slot after ours expired.
    if (it != states_.end() && (it->second.expired() || it->second.lock().get() == state)) {
      states_.erase(it);
    }
  }
  std::shared_ptr<ModelState> Find(const Model* model) {
    absl::MutexLock lock(&mu_);
    auto it = states_.find(model);
    return it == states_.end() ? nullptr : it->second.lock();
  }

 private:
  absl::Mutex mu_;
  absl::flat_hash_map<const Model*, std::weak_ptr<ModelState>> states_ ABSL_GUARDED_BY(mu_);
};

StateIndex& Index() {
  static StateIndex* index = new StateIndex();  // never destroyed: usable at exit
  return *index;
}

ModelInfo BuildInfo(const Model& m) {
  ModelInfo info;
  info.name = m.name();
  info.version = m.version();
  info.config_json = m.config().dump();
  info.input_width = m.input_width();
  info.input_height = m.input_height();
  info.max_tokens = m.max_tokens();
  info.vision_only = m.vision_only();
  info.mask_threshold = m.cfg().res.mask_threshold;
  info.nms_iou_threshold = m.cfg().rec.nms_iou_threshold;
  info.score_threshold = m.cfg().rec.score_threshold;
  info.parameters = m.total_parameters();
  info.macs_per_sample = m.total_macs();
  for (const ModuleStats& s : m.module_stats())
    info.modules.push_back({s.name, s.parameters, s.macs});
  return info;
}

}  // namespace

ModelState::~ModelState() {
  if (model != nullptr) Index().Remove(model.get(), this);
}

absl::StatusOr<std::shared_ptr<ModelState>> CreateModelState(std::shared_ptr<const Model> model,
                                                             const LoadOptions& options) {
  if (model == nullptr) return absl::FailedPreconditionError("no model");
  auto state = std::make_shared<ModelState>();
  state->options = options;
  state->info = BuildInfo(*model);
  auto pc = pre::PreprocessConfigFromJson(model->config());
  if (!pc.ok()) return pc.status();
  if (pc->input_h != model->input_height() || pc->input_w != model->input_width()) {
    return absl::InvalidArgumentError("config key 'input_size' disagrees with the model");
  }
  state->pre_config = *pc;
  state->normalizer = std::make_unique<pre::ImageNormalizer>(*pc);
  state->rvp = std::make_unique<pre::RvpBuilder>(*pc);
  const auto bytes = model->tokenizer_model();
  if (bytes.empty()) {
    return absl::InvalidArgumentError(
        "model has no 'tokenizer.model' tensor (SentencePiece model)");
  }
  auto tok = tokenizer::Tokenizer::FromModelBytes(
      std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
      {.max_tokens = model->max_tokens()});
  if (!tok.ok()) return tok.status();
  // A piece without an embedding row would pass loading and fail every batch it joins.
  if ((*tok)->vocab_size() > model->vocab_size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("model: the tokenizer has ", (*tok)->vocab_size(),
                     " pieces but text_encoder.vocab_size is ", model->vocab_size(),
                     " (every piece needs an embedding row)"));
  }
  state->tokenizer = std::move(*tok);
  state->cache = std::make_unique<PromptCache>(options.prompt_cache_entries);
  state->model = std::move(model);
  Index().Add(state->model.get(), state);
  return state;
}

std::shared_ptr<ModelState> FindModelState(const Model* model) { return Index().Find(model); }

}  // namespace potamoi::engine::internal
