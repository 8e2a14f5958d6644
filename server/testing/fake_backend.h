// A stand-in for the engine with the engine's contract (engine/api/engine.h) and
// controllable timing, for tests and for running the daemon before the engine exists.
// potamoi-server-fake selects it with --model fake[:key=value,...]:
//   batch_ms=20   time per batch        sample_ms=2   extra time per sample
//   prep_ms=0     time per Prepare      instances=N   overrides --instances
// Prepare validates like the engine: encoded bytes must start with a PNG or JPEG
// signature ("image: not a PNG or JPEG file" otherwise) and a PNG must end with its IEND
// chunk (a PNG cut short fails decoding, as in the engine), raw buffers are taken as given
// (the service already checked their size). Run answers one target per sample, a box in
// the middle quarter of the image with score 0.9, and all-background masks. Its ModelInfo
// carries score_threshold 0.3.
//
// Tests can hold every batch at the start of Run (Hold / Release) to make queueing,
// cancellation and drain deterministic. Thread-safety: as InferenceBackend.
#pragma once

#include <atomic>
#include <memory>
#include <set>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/service/backend.h"

namespace potamoi::server {

struct FakeBackendOptions {
  int instances = 1;
  int max_batch_size = 8;
  double batch_ms = 20;
  double sample_ms = 2;
  double prep_ms = 0;
  double load_ms = 0;  // CreateBackend takes this long, as a large model's load does
};

// Parses "fake" or "fake:batch_ms=5,sample_ms=1,..."; InvalidArgument otherwise.
absl::StatusOr<FakeBackendOptions> ParseFakeModelSpec(const std::string& spec,
                                                      FakeBackendOptions defaults);

// A batch with a sample of this prompt fails (InternalError), as a broken engine's would.
inline constexpr char kFakeFailingPrompt[] = "fake backend: fail this batch";

class FakeBackend final : public InferenceBackend {
 public:
  explicit FakeBackend(const FakeBackendOptions& options);

  absl::StatusOr<engine::PreparedSample> Prepare(const engine::GroundInput& input) const override;
  // Empty, or only C0 controls and DEL (what the engine's tokenizer leaves nothing of):
  // InvalidArgument, as the engine's.
  absl::Status CheckPrompt(std::string_view prompt) const override;
  absl::StatusOr<std::vector<engine::GroundOutput>> Run(
      int instance, std::span<const engine::PreparedSample> samples,
      std::span<const engine::RunOptions> options) override;
  absl::Status Warmup() override { return absl::OkStatus(); }
  int instances() const override { return options_.instances; }
  int max_batch_size() const override { return options_.max_batch_size; }
  const engine::ModelInfo& info() const override { return info_; }
  engine::PromptCacheStats prompt_cache_stats() const override;

  // Batches block at the start of Run until Release().
  void Hold();
  void Release();
  // Batches that have entered Run (held or not).
  int batches_started() const { return batches_started_.load(); }
  // Prepare calls begun.
  int prepares_started() const { return prepares_started_.load(); }
  // Blocks until `n` batches have entered Run.
  void AwaitBatchesStarted(int n) const;

 private:
  const FakeBackendOptions options_;
  engine::ModelInfo info_;
  mutable absl::Mutex mu_;
  bool held_ ABSL_GUARDED_BY(mu_) = false;
  mutable std::set<std::string> prompts_ ABSL_GUARDED_BY(mu_);
  mutable engine::PromptCacheStats cache_ ABSL_GUARDED_BY(mu_);
  std::atomic<int> batches_started_{0};
  mutable std::atomic<int> prepares_started_{0};
};

}  // namespace potamoi::server
