// What every Engine built on one Model shares (internal to engine/api): the model, its
// ModelInfo, the preprocessing tables, the tokenizer and the prompt cache.
//
// LoadModel creates the ModelState and returns a shared_ptr<const Model> that aliases it
// (the pointer owns the state, and the state owns the model), so the state lives exactly
// as long as some copy of that pointer. Engines and GetModelInfo find the state of a
// Model through a small process-wide index of live states (const Model* -> weak_ptr),
// which holds no ownership; an Engine built on a Model that did not come from LoadModel
// creates a state with default LoadOptions and registers it while that state lives.
#pragma once

#include <memory>

#include "absl/status/statusor.h"
#include "engine/api/engine.h"
#include "engine/cache/prompt_cache.h"
#include "engine/pre/image_tensor.h"
#include "engine/pre/preprocess_config.h"
#include "engine/pre/rvp_map.h"
#include "engine/tokenizer/tokenizer.h"

namespace potamoi::engine::internal {

struct ModelState {
  ~ModelState();

  std::shared_ptr<const Model> model;
  LoadOptions options;
  ModelInfo info;
  pre::PreprocessConfig pre_config;
  std::unique_ptr<pre::ImageNormalizer> normalizer;
  std::unique_ptr<pre::RvpBuilder> rvp;
  std::unique_ptr<tokenizer::Tokenizer> tokenizer;
  std::unique_ptr<PromptCache> cache;
};

// Builds (and registers) the state of `model`. InvalidArgument when the model has no or
// an unparsable tokenizer, or a bad preprocessing config.
absl::StatusOr<std::shared_ptr<ModelState>> CreateModelState(std::shared_ptr<const Model> model,
                                                             const LoadOptions& options);
// The live state of `model`, or null.
std::shared_ptr<ModelState> FindModelState(const Model* model);

}  // namespace potamoi::engine::internal
