// InferenceBackend on the real engine (engine/api/engine.h): one shared immutable Model,
// `instances` Engine objects with `threads_per_instance` intra-op threads each.
#include <memory>
#include <vector>

#include "absl/strings/str_cat.h"
#include "engine/api/engine.h"
#include "server/service/backend.h"
#include "spdlog/spdlog.h"

namespace potamoi::server {
namespace {

class EngineBackend final : public InferenceBackend {
 public:
  EngineBackend(std::shared_ptr<const engine::Model> model, const ServerConfig& config)
      : model_(std::move(model)), max_batch_size_(config.max_batch_size) {
    for (int i = 0; i < config.instances; ++i) {
      engines_.push_back(std::make_unique<engine::Engine>(
          model_, engine::EngineOptions{.n_threads = config.threads_per_instance,
                                        .max_batch_size = config.max_batch_size}));
    }
  }

  absl::StatusOr<engine::PreparedSample> Prepare(const engine::GroundInput& input) const override {
    return engines_[0]->Prepare(input);  // const and thread-safe
  }
  absl::Status CheckPrompt(std::string_view prompt) const override {
    return engines_[0]->CheckPrompt(prompt);
  }

  absl::StatusOr<std::vector<engine::GroundOutput>> Run(
      int instance, std::span<const engine::PreparedSample> samples,
      std::span<const engine::RunOptions> options) override {
    return engines_.at(instance)->Run(samples, options);
  }

  // A mid-grey frame of the model's input size and a short prompt, a full batch per
  // instance: touches every buffer and kernel before the first real request.
  absl::Status Warmup() override {
    const engine::ModelInfo& mi = info();
    const int w = mi.input_width > 0 ? mi.input_width : 640;
    const int h = mi.input_height > 0 ? mi.input_height : 640;
    std::vector<uint8_t> pixels(static_cast<size_t>(w) * h * 3, 128);
    engine::GroundInput input;
    input.image = {engine::PixelFormat::kRgb8, pixels, w, h};
    input.prompt = "the boat on the left";
    auto sample = engines_[0]->Prepare(input);
    if (!sample.ok()) return sample.status();
    std::vector<engine::PreparedSample> batch;
    for (int i = 0; i < max_batch_size_; ++i) batch.push_back(*sample);
    std::vector<engine::RunOptions> options(batch.size());
    for (auto& e : engines_) {
      auto out = e->Run(batch, options);
      if (!out.ok()) {
        return absl::Status(out.status().code(),
                            absl::StrCat("warm-up batch failed: ", out.status().message()));
      }
    }
    return absl::OkStatus();
  }

  int instances() const override { return static_cast<int>(engines_.size()); }
  int max_batch_size() const override { return engines_[0]->max_batch_size(); }
  const engine::ModelInfo& info() const override { return engine::GetModelInfo(*model_); }
  engine::PromptCacheStats prompt_cache_stats() const override {
    return engines_[0]->prompt_cache_stats();
  }

 private:
  std::shared_ptr<const engine::Model> model_;
  const int max_batch_size_;
  std::vector<std::unique_ptr<engine::Engine>> engines_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<InferenceBackend>> CreateBackend(const ServerConfig& config) {
  if (config.model_path.empty()) {
    return absl::InvalidArgumentError("--model is required (a .safetensors file)");
  }
  engine::LoadOptions load;
  load.max_image_pixels = config.max_image_pixels;
  load.max_prompt_chars = static_cast<size_t>(config.max_prompt_chars);
  load.prompt_cache_entries = static_cast<size_t>(config.prompt_cache_entries);
  auto model = engine::LoadModel(config.model_path, load);
  if (!model.ok()) return model.status();
  return std::make_unique<EngineBackend>(std::move(*model), config);
}

}  // namespace potamoi::server
