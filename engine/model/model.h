// Model and Session: the Potamoi network on CPU.
//
//   POTAMOI_ASSIGN_OR_RETURN(std::shared_ptr<const Model> model,
//                            Model::Load("models/potamoi-nano.safetensors"));
//   ThreadPool pool(2);
//   Session session(*model, /*max_batch=*/8, &pool);
//   std::vector<float> text(n_tokens * model->hidden_size());
//   POTAMOI_RETURN_IF_ERROR(session.EncodeText(ids.data(), n_tokens, text.data()));
//   ... pad the per-prompt encodings to [B, l_max, hidden] with a [B, l_max] mask ...
//   Session::Outputs out;
//   POTAMOI_RETURN_IF_ERROR(session.Forward(batch, image, rvp, text, mask, l_max, &out));
//   // out.rec[0..3]: [B, 4*reg_max+nc, Hi, Wi] (P2..P5); out.seg: [B, 2, H, W] logits
//
// Model is immutable after Load() and safe to share between threads and Sessions: it holds
// the parsed config, the memory-mapped weights file and the network built from the config
// (train-time branches and BN folded at load). A Session owns the scratch memory for one
// batch at a time (an Arena sized by the first Forward and reused afterwards) and is used
// by one thread of control at a time; several Sessions may run on one Model concurrently.
//
// The network, module by module (one file each in engine/model/):
//   image  → fastvit (4 stages)                          ─┐
//   rvp    → radar_encoder (4 stages) → arw (stages 2-4) ─┴→ F_S = F_I + ARW(F_R)
//   tokens → albert (EncodeText) → text [B, L, hidden]
//   (F_S, text) → mhsca or mhca (stages 2-4) → pan → P2..P5 → rec_head (per level)
//                                                      P2..P4 → res_head → seg logits
// vision_only models have no radar branch: F_S = F_I and `rvp` must be null.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "engine/base/thread_pool.h"
#include "engine/model/config.h"
#include "engine/tensor/arena.h"
#include "engine/tensor/tensor.h"
#include "nlohmann/json.hpp"

namespace potamoi::engine {

class WeightFile;  // engine/weights/reader.h
class Network;     // engine/model/network.h: the built modules (internal)

// Parameters and multiply-accumulates of one module for one sample at the model's input
// size, counted the way tools/reference's flops counter counts them (docs/engine.md).
// Same fields as api/engine.h's ModuleCost.
struct ModuleStats {
  std::string name;  // e.g. "image_encoder", "radar_encoder", "arw", "text_encoder", ...
  uint64_t parameters = 0;
  uint64_t macs = 0;
};

// Wall time of one module in the last Forward / EncodeText call.
struct ModuleTiming {
  std::string name;
  double ms = 0;
};

class Model {
 public:
  // Memory-maps, validates and builds the model in `path` (a .safetensors file written by
  // tools/reference/export.py). Errors: NotFound / PermissionDenied (cannot open),
  // DataLoss (corrupt file: header, offsets, dtype, size), InvalidArgument (config: bad or
  // unknown keys, inconsistent values; tensors missing or of the wrong shape), each with
  // the tensor or key name and expected vs. got.
  static absl::StatusOr<std::shared_ptr<const Model>> Load(const std::string& path);

  ~Model();
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;

  // The config JSON of the file's metadata, as stored (validated).
  const nlohmann::json& config() const { return config_json_; }
  const ModelConfig& cfg() const { return cfg_; }
  const std::string& name() const { return name_; }        // metadata "name"
  const std::string& version() const { return version_; }  // metadata "version"
  const std::string& path() const { return path_; }

  int input_height() const { return cfg_.input_h; }
  int input_width() const { return cfg_.input_w; }
  int max_tokens() const { return cfg_.max_tokens; }
  int hidden_size() const { return cfg_.text.hidden_size; }  // ALBERT width (768)
  int vocab_size() const { return cfg_.text.vocab_size; }
  bool vision_only() const { return cfg_.vision_only; }
  int reg_max() const { return cfg_.rec.reg_max; }
  int num_classes() const { return cfg_.rec.nc; }
  int rec_channels() const { return 4 * cfg_.rec.reg_max + cfg_.rec.nc; }
  int seg_classes() const { return cfg_.res.num_classes; }
  // Strides of P2..P5 (8, 16, 32, 64) and their sizes at the model's input size.
  std::array<int, 4> level_strides() const { return {8, 16, 32, 64}; }

  // The bytes of the embedded SentencePiece model (tensor "tokenizer.model", U8). Empty
  // if the file has none. Valid while the Model lives.
  std::span<const uint8_t> tokenizer_model() const { return tokenizer_model_; }

  // Per-module parameters and MACs (one sample at input_height x input_width, text of
  // max_tokens tokens), in network order, and their totals.
  const std::vector<ModuleStats>& module_stats() const { return module_stats_; }
  uint64_t total_parameters() const;
  uint64_t total_macs() const;

  const Network& network() const { return *network_; }  // internal: used by Session

 private:
  Model();
  std::string path_, name_, version_;
  nlohmann::json config_json_;
  ModelConfig cfg_;
  // The weight file itself is not kept: the network holds its own copies of the tensors
  // (repacked at build), so the file's bytes are freed once Load returns.
  std::vector<uint8_t> tokenizer_model_;
  std::unique_ptr<Network> network_;
  std::vector<ModuleStats> module_stats_;
};

class Session {
 public:
  // The heads of one batch. Views into the Session's arena: valid until the next Forward,
  // EncodeText or destruction of the Session.
  struct Outputs {
    int batch = 0;
    std::array<Tensor, 4> rec;  // P2..P5: [B, 4*reg_max+nc, H/s, W/s], s = 8, 16, 32, 64
                                // channels [box DFL logits (l,t,r,b) x reg_max | cls nc]
    Tensor seg;                 // [B, num_classes(2), H, W] logits; class 0 = background
  };

  // Called at module boundaries with the tensor's name (names as in the reference's
  // fixtures, e.g. "image_encoder.stage2", docs/engine.md) and a view valid only during
  // the call. For parity tests and debugging; costs nothing when unset.
  using DebugHook = std::function<void(std::string_view name, const Tensor& tensor)>;

  // `model` must outlive the Session. max_batch >= 1 bounds Forward's batch. `pool` (may
  // be null: single-threaded) is borrowed and must outlive the Session. No memory is
  // reserved until the first call.
  Session(const Model& model, int max_batch, ThreadPool* pool);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const Model& model() const { return model_; }
  int max_batch() const { return max_batch_; }

  // ALBERT on ONE prompt, unpadded: ids[0..n_tokens) including [CLS]/[SEP];
  // out: [n_tokens, hidden_size] floats, caller-owned. The result equals the rows of a
  // padded batched run, so it can be cached per prompt.
  // InvalidArgument: n_tokens < 1 or > max_tokens, an id outside [0, vocab_size).
  absl::Status EncodeText(const int32_t* ids, int n_tokens, float* out);
  // Batched variant: ids [batch, l_max] padded, mask [batch, l_max] (1 = real token),
  // out [batch, l_max, hidden_size] (rows of padded tokens are computed but meaningless).
  absl::Status EncodeTextBatch(int batch, const int32_t* ids, const uint8_t* mask, int l_max,
                               float* out);

  // The vision-language network on one batch.
  //   image:     [batch, 3, H, W] normalised (H, W = input_height/width)
  //   rvp:       [batch, 3, H, W] radar map; must be null iff the model is vision_only
  //   text:      [batch, l_max, hidden_size] ALBERT outputs, rows >= a sample's length
  //              are padding (any finite value)
  //   text_mask: [batch, l_max], 1 = real token, 0 = padding; every sample needs >= 1
  //   l_max:     1..max_tokens
  // InvalidArgument: batch outside [1, max_batch], l_max out of range, null inputs, rvp
  // given to a vision-only model (or missing for a fusion model), an all-padding mask.
  absl::Status Forward(int batch, const float* image, const float* rvp, const float* text,
                       const uint8_t* text_mask, int l_max, Outputs* out);

  void set_debug_hook(DebugHook hook) { debug_hook_ = std::move(hook); }
  // Per-module wall times of the last Forward (or EncodeText*), in execution order.
  const std::vector<ModuleTiming>& timings() const { return timings_; }
  // Scratch bytes currently reserved and the arena's heap allocations so far (stays
  // constant after warm-up for a fixed batch size).
  size_t scratch_bytes() const { return arena_.capacity_bytes(); }
  uint64_t scratch_heap_allocations() const { return arena_.heap_allocations(); }

 private:
  const Model& model_;
  const int max_batch_;
  ThreadPool* pool_;
  Arena arena_;
  DebugHook debug_hook_;  // same type as TapFn (engine/model/module.h)
  std::vector<ModuleTiming> timings_;
};

}  // namespace potamoi::engine
