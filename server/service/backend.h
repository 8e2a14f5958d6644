// What the pipeline runs requests on: the engine (engine_backend.cc, engine/api/engine.h)
// or a stand-in for tests (server/testing/fake_backend.h). The binary links exactly one
// implementation of CreateBackend: potamoi-server the engine's, potamoi-server-fake the
// fake's.
#pragma once

#include <memory>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/api/engine.h"
#include "server/config/server_config.h"

namespace potamoi::server {

class InferenceBackend {
 public:
  virtual ~InferenceBackend() = default;

  // Thread-safe: decode, resize, project radar, tokenise (engine::Engine::Prepare).
  // InvalidArgument for bad inputs.
  virtual absl::StatusOr<engine::PreparedSample> Prepare(
      const engine::GroundInput& input) const = 0;

  // Thread-safe: Prepare's checks of a prompt alone (engine::Engine::CheckPrompt).
  virtual absl::Status CheckPrompt(std::string_view prompt) const = 0;

  // Runs one batch on engine instance `instance` (0 <= instance < instances()); one
  // caller at a time per instance. One output per sample, in order.
  virtual absl::StatusOr<std::vector<engine::GroundOutput>> Run(
      int instance, std::span<const engine::PreparedSample> samples,
      std::span<const engine::RunOptions> options) = 0;

  // Runs a synthetic full batch on every instance once, before the server reports
  // SERVING (first-touch allocations, caches). Not concurrent with Run.
  virtual absl::Status Warmup() = 0;

  virtual int instances() const = 0;
  virtual int max_batch_size() const = 0;
  virtual const engine::ModelInfo& info() const = 0;
  virtual engine::PromptCacheStats prompt_cache_stats() const = 0;
};

// Loads config.model_path and builds config.instances engines of
// config.threads_per_instance threads. Errors from the loader (NotFound, DataLoss,
// InvalidArgument) pass through.
absl::StatusOr<std::unique_ptr<InferenceBackend>> CreateBackend(const ServerConfig& config);

}  // namespace potamoi::server
