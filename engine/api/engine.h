// The engine's public face: what the daemon, the client tools and the benchmarks use.
//
//   auto model = potamoi::engine::LoadModel("models/potamoi-nano.safetensors", {});
//   potamoi::engine::Engine engine(*model, {.n_threads = 2});
//   auto prepared = engine.Prepare(input);          // any thread; decode + RVP + tokens
//   std::vector<PreparedSample> batch = ...;
//   auto outputs = engine.Run(batch, options);      // one instance = one thread of control
//
// The Model is immutable and shared by every Engine built on it; an Engine owns the
// scratch memory for one batch at a time and its intra-op thread pool, so several engines
// on one model run concurrently. Errors are absl::Status values; nothing here throws.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "data/rle.h"
#include "engine/post/color_check.h"

namespace potamoi::engine {

class Model;       // engine/model: weights + network graph, immutable after load
class EngineImpl;  // per-instance state

enum class PixelFormat { kEncoded, kRgb8, kBgr8 };

// A camera frame. For kEncoded, `bytes` holds a JPEG/PNG file; otherwise raw pixels of
// width x height x 3 bytes, row-major. The data is borrowed for the duration of Prepare.
struct ImageView {
  PixelFormat format = PixelFormat::kEncoded;
  std::span<const uint8_t> bytes;
  int width = 0, height = 0;  // raw formats only
};

// Radar point, radar frame (x right, y down, z forward; m), compensated radial velocity
// (m/s), power (dB). range < 0 means "absent": computed as |(x, y, z)|.
struct RadarPoint {
  float x = 0, y = 0, z = 0, velocity = 0, power = 0, range = -1;
};

struct Calibration {
  std::array<double, 9> intrinsics{};        // K, row-major
  std::array<double, 16> radar_to_camera{};  // T, row-major
};

struct GroundInput {
  ImageView image;
  std::span<const RadarPoint> points;
  Calibration calibration;
  std::string prompt;
  // false: Prepare skips the colour check's pixel map (PreparedSample::color_map), which
  // costs about 1.6 ms at 384 x 640, for a request that turns the colour check off; a Run
  // that asks for the check on such a sample then leaves the scores as they are.
  bool map_colors = true;
};

enum class MaskMode { kNone, kUnion, kPerTarget };

// Which radar points a target's range and speed come from (docs/api.md). kBox: every
// point inside its box; kMask: those in the predicted mask within the box, the box's when
// the mask holds none. With the shipped model's masks the box is the more accurate
// (docs/engine.md, post-processing); kMask leaves out a nearer, unreferred object that
// overlaps the box, if the mask head can be trusted.
enum class RadarRegion { kBox, kMask };

struct RunOptions {
  // 0: the model's rec_head.score_threshold (0.25 unless calibrated on validation by
  // tools/reference/calibrate_score.py); else a value in (0, 1]: boxes scoring above it.
  float score_threshold = 0;
  // 0: the model's rec_head.nms_iou_threshold (0.7 unless calibrated on validation by
  // tools/reference/calibrate_nms.py); else a value in (0, 1].
  float nms_iou_threshold = 0;
  // The answer's first max_targets targets (best first, after every check): a smaller
  // value cuts the same answer shorter, it never changes which targets come first.
  int max_targets = 100;
  MaskMode mask_mode = MaskMode::kUnion;
  RadarRegion radar_region = RadarRegion::kBox;
  // Foreground probability in (0, 1) above which a pixel is in the mask; 0: the model's
  // res_head.mask_threshold (calibrated on validation by tools/reference/calibrate_mask.py).
  float mask_threshold = 0;
  // Check each target's radar answer against the prompt's distance, motion and
  // nearest / farthest constraints and lower the scores of those that contradict them
  // (engine/post/radar_check.h), before score_threshold. false: the network's scores.
  bool radar_check = true;
  // Check each target's box against the prompt's "on the left / right / in the middle"
  // and leftmost / rightmost (engine/post/position_check.h), after the radar check.
  bool position_check = true;
  // Check each target's pixels against the colour the prompt names ("the red boat") and
  // lower the scores of those in another colour (engine/post/color_check.h).
  bool color_check = true;
  // Lower the scores of the targets after the k best when the prompt names k targets
  // ("the boat": one; "the two nearest buoys": two; engine/post/count_check.h), last.
  bool count_check = true;
  // After NMS, lower the boxes lying mostly inside a larger, about as well scored box (the
  // model's rec_head.nested_*; engine/post/box_decode.h), before the checks. false: NMS's
  // boxes as they are (a deployment whose targets sit on other objects, say).
  bool nested_suppression = true;
};

// Longest image side accepted, whatever the pixel cap: masks are decoded back at the
// original size, and a 1 x 20M-pixel frame would cost seconds there for one pixel column.
inline constexpr int kMaxImageSide = 16384;

struct LoadOptions {
  int64_t max_image_pixels = 40'000'000;  // larger inputs are InvalidArgument
  size_t max_prompt_chars = 4096;         // longer prompts are InvalidArgument
  size_t prompt_cache_entries = 256;      // LRU of text encodings; 0 disables it
};

struct EngineOptions {
  int n_threads = 1;       // intra-op threads of this instance
  int max_batch_size = 8;  // scratch is sized for this at construction
};

// Decoded, resized and normalised inputs of one sample, ready to batch. Run checks what a
// caller may have built or edited (sizes, ids, points) as it checks its options.
struct PreparedSample {
  int original_width = 0, original_height = 0;
  std::vector<float> image;        // [3, H, W] normalised, model input size
  std::vector<float> rvp;          // [3, H, W] radar map (empty for vision-only models)
  std::vector<int32_t> token_ids;  // [L] incl. [CLS]/[SEP], unpadded
  bool prompt_truncated = false;
  std::string prompt;  // normalised text, the prompt-cache key
  // Points kept after projection (inside the image, finite), in original pixels, for
  // per-target range and velocity.
  struct ProjectedPoint {
    float u, v, range, velocity;
  };
  std::vector<ProjectedPoint> projected_points;
  int points_dropped = 0;
  // The frame's pixels of the prompt's colour, when it names one (the colour check);
  // empty otherwise.
  post::ColorMap color_map;
  double preprocess_ms = 0;
};

struct GroundedTarget {
  std::array<float, 4> box{};  // x1, y1, x2, y2 in original pixels
  float score = 0;
  // Medians over the nearest cluster of the radar points in the run's RadarRegion
  // (engine/post/radar_cluster.h); radar_point_count is that cluster's size.
  float range_m = 0, radial_velocity_mps = 0;
  int radar_point_count = 0;
  bool radar_from_box = false;  // the box's points were used (kBox, or kMask's fallback)
  // The radar check lowered its score (RunOptions::radar_check): its range or motion
  // contradicts the prompt (or it stands still along the beam where the prompt asks for a
  // speed), or it is not among the k nearest / farthest / fastest the prompt asks for.
  bool radar_mismatch = false, radar_outside_order = false;
  // The position check lowered it (RunOptions::position_check): its box is outside the
  // third of the frame the prompt names, or not among the k leftmost / rightmost.
  bool position_mismatch = false, position_outside_order = false;
  // The colour check lowered it (RunOptions::color_check): its pixels are of another
  // colour than the prompt names.
  bool color_mismatch = false;
  // The count check lowered it (RunOptions::count_check): it is not among the k best
  // targets of a prompt that names k.
  bool beyond_count = false;
  data::RleMask mask;  // only with MaskMode::kPerTarget
};

struct GroundOutput {
  std::vector<GroundedTarget> targets;  // best first
  data::RleMask mask;                   // union; empty with MaskMode::kNone
  bool prompt_truncated = false;
  int points_dropped = 0;
  // Targets whose score the radar check lowered, those it then cut at the threshold too.
  int radar_check_lowered = 0;
  int position_check_lowered = 0;  // the same for the position check
  int color_check_lowered = 0;     // and for the colour check
  int count_check_lowered = 0;     // and for the count check
  double preprocess_ms = 0, inference_ms = 0, postprocess_ms = 0;
};

struct ModuleCost {
  std::string name;
  uint64_t parameters = 0, macs = 0;
};

struct ModelInfo {
  std::string name, version, config_json;
  int input_width = 0, input_height = 0, max_tokens = 0;
  bool vision_only = false;
  float mask_threshold = 0.5f;     // res_head.mask_threshold: RunOptions' default
  float nms_iou_threshold = 0.7f;  // rec_head.nms_iou_threshold: RunOptions' default
  float score_threshold = 0.25f;   // rec_head.score_threshold: RunOptions' default
  uint64_t parameters = 0, macs_per_sample = 0;
  std::vector<ModuleCost> modules;
};

// Wall time of one stage of the last Run: the network's modules as the Session reports
// them (for example "image_encoder", "pan"), plus "text" (prompt cache + text encoder for
// cache misses) and "postprocess" (all samples).
struct ModuleTime {
  std::string name;
  double ms = 0;
};

struct PromptCacheStats {
  uint64_t hits = 0, misses = 0;
  size_t entries = 0;
};

// Reads and validates a .safetensors model exported by tools/reference/export.py.
// NotFound / DataLoss (corrupt file) / InvalidArgument (bad config or tensor shapes, no or
// unparsable tokenizer.model). The returned pointer also owns what the Engines of this
// model share: the tokenizer, the prompt cache and `options`.
absl::StatusOr<std::shared_ptr<const Model>> LoadModel(const std::string& path,
                                                       const LoadOptions& options);
// The model's description. For a model from LoadModel (or one with a live Engine); other
// models get an empty ModelInfo. The reference stays valid while the model lives.
const ModelInfo& GetModelInfo(const Model& model);

// Builds a Calibration from flat row-major arrays as they arrive over the wire:
// intrinsics of 9 (K, 3x3) or 12 values (a 3x4 projection [K | 0]), radar_to_camera of 16
// (4x4). InvalidArgument for any other length, non-finite values, a singular K or one
// whose bottom row is not [0, 0, k > 0], or a T whose bottom row is not [0, 0, 0, 1] (Prepare
// applies the same value checks).
absl::StatusOr<Calibration> MakeCalibration(std::span<const double> intrinsics,
                                            std::span<const double> radar_to_camera);

class Engine {
 public:
  Engine(std::shared_ptr<const Model> model, const EngineOptions& options);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // Thread-safe (const): decode, resize, normalise, project radar, tokenise.
  // InvalidArgument for empty/corrupt/oversized images, bad pixel buffers, empty or
  // oversized prompts (more than LoadOptions::max_prompt_chars code points, or nothing
  // left after normalisation), invalid UTF-8, wrong calibration (checked when there are
  // points). Non-finite points are dropped and counted in points_dropped, as are points
  // behind the camera or outside the image. FailedPrecondition when the Engine has no
  // usable model.
  absl::StatusOr<PreparedSample> Prepare(const GroundInput& input) const;
  // Prepare's checks of a prompt alone (length, UTF-8, something left to read), for a
  // caller that must know before it keeps the prompt (a stream's prompt). Thread-safe.
  absl::Status CheckPrompt(std::string_view prompt) const;

  // Runs samples.size() <= max_batch_size samples as one batch and postprocesses each.
  // Not thread-safe: one caller at a time per Engine. An empty span gives an empty result.
  // InvalidArgument for more than max_batch_size samples, a sample whose tensors do not
  // match the model (size, token ids), or non-finite / out-of-range RunOptions.
  // Text features come from the model's prompt cache (key: the normalised prompt) or are
  // computed per prompt; the batch's text is padded to its longest prompt with a mask.
  // Per-target radar statistics use the points in the target's box (RadarRegion::kBox, the
  // default) or in its part of the union mask (kMask, computed even with MaskMode::kNone).
  absl::StatusOr<std::vector<GroundOutput>> Run(std::span<const PreparedSample> samples,
                                                const RunOptions& options);
  // As Run, with options per sample (the daemon batches requests with different options);
  // options.size() must be samples.size() (or 1, applied to all).
  absl::StatusOr<std::vector<GroundOutput>> Run(std::span<const PreparedSample> samples,
                                                std::span<const RunOptions> options);

  const ModelInfo& info() const;
  // Per-stage wall times of the last successful Run, in execution order (empty before).
  // Not thread-safe: call from the thread that calls Run.
  std::vector<ModuleTime> last_run_times() const;
  // Prompt cache counters, shared by all engines on the same model.
  PromptCacheStats prompt_cache_stats() const;
  int max_batch_size() const;

 private:
  std::unique_ptr<EngineImpl> impl_;
};

}  // namespace potamoi::engine
