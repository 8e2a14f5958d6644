// Engine facade: Prepare (decode, resize, normalise, RVP, tokenise) and batched Run
// (prompt cache + EncodeText, padding, Session::Forward, post-processing per sample).
#include "engine/api/engine.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <utility>

#include "absl/strings/str_cat.h"
#include "engine/api/model_state.h"
#include "engine/base/thread_pool.h"
#include "engine/model/model.h"
#include "engine/post/box_decode.h"
#include "engine/post/color_check.h"
#include "engine/post/count_check.h"
#include "engine/post/mask_decode.h"
#include "engine/post/position_check.h"
#include "engine/post/radar_check.h"
#include "engine/pre/image_decode.h"
#include "opencv2/core/mat.hpp"

namespace potamoi::engine {
namespace {

using Clock = std::chrono::steady_clock;

// NMS survivors the prompt checks weigh against each other before the answer is cut to the
// request's max_targets (the reference decoder's default max_det).
constexpr int kCheckedCandidates = 300;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

size_t CodePoints(std::string_view s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

absl::Status CheckOptions(const RunOptions& o) {
  if (!std::isfinite(o.score_threshold) || o.score_threshold < 0 || o.score_threshold > 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "score_threshold: expected 0 (the model's) or a value in (0, 1], got ", o.score_threshold));
  }
  if (!std::isfinite(o.nms_iou_threshold) || o.nms_iou_threshold < 0 || o.nms_iou_threshold > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("nms_iou_threshold: expected 0 (the model's) or a value in (0, 1], got ",
                     o.nms_iou_threshold));
  }
  if (o.max_targets < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_targets: expected >= 0, got ", o.max_targets));
  }
  if (o.mask_mode != MaskMode::kNone && o.mask_mode != MaskMode::kUnion &&
      o.mask_mode != MaskMode::kPerTarget) {
    return absl::InvalidArgumentError("mask_mode: unknown value");
  }
  if (o.radar_region != RadarRegion::kBox && o.radar_region != RadarRegion::kMask) {
    return absl::InvalidArgumentError("radar_region: unknown value");
  }
  if (!std::isfinite(o.mask_threshold) || o.mask_threshold < 0 || o.mask_threshold >= 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mask_threshold: expected 0 (the model's) or a value in (0, 1), got ", o.mask_threshold));
  }
  return absl::OkStatus();
}

}  // namespace

class EngineImpl {
 public:
  EngineImpl(std::shared_ptr<const Model> model, const EngineOptions& options);

  absl::StatusOr<PreparedSample> Prepare(const GroundInput& input) const;
  absl::StatusOr<tokenizer::Tokens> EncodePrompt(std::string_view prompt) const;
  absl::StatusOr<std::vector<GroundOutput>> Run(std::span<const PreparedSample> samples,
                                                std::span<const RunOptions> options);
  const ModelInfo& info() const { return state_ != nullptr ? state_->info : empty_info_; }
  PromptCacheStats cache_stats() const;
  int max_batch_size() const { return max_batch_; }
  std::vector<ModuleTime> last_run_times() const;

 private:
  absl::Status CheckSample(const PreparedSample& s, size_t index) const;
  // Text features of sample b into the padded batch buffers.
  absl::Status GatherText(std::span<const PreparedSample> samples, int* l_max);
  void Postprocess(const PreparedSample& s, int b, const Session::Outputs& out,
                   const RunOptions& options, GroundOutput* result);
  void ApplyPromptChecks(const PreparedSample& s, const RunOptions& o, bool has_radar,
                         float min_score, GroundOutput* result);

  std::shared_ptr<const Model> model_;
  std::shared_ptr<internal::ModelState> state_;
  absl::Status init_status_;
  ModelInfo empty_info_;
  int max_batch_ = 1;
  int hidden_ = 0, max_tokens_ = 0;
  int64_t sample_floats_ = 0;  // 3 * H * W
  std::unique_ptr<ThreadPool> pool_;
  std::unique_ptr<Session> session_;

  // Scratch reused by every Run (sized at construction for max_batch).
  std::vector<float> image_batch_, rvp_batch_;             // [max_batch, 3, H, W]
  std::vector<float> text_batch_;                          // [max_batch, max_tokens, hidden]
  std::vector<uint8_t> text_mask_;                         // [max_batch, max_tokens]
  std::vector<float> encode_scratch_;                      // [max_tokens, hidden]
  std::vector<std::shared_ptr<const TextFeatures>> text_;  // per sample of the batch
  post::BoxDecoder boxes_;
  post::MaskDecoder masks_;
  std::vector<post::Detection> detections_;
  std::vector<post::RadarReturn> radar_returns_;
  std::vector<post::RadarAnswer> radar_answers_;
  std::vector<post::PositionAnswer> position_answers_;
  std::vector<post::ColorAnswer> color_answers_;
  std::vector<float> count_scores_;
  double last_text_ms_ = 0, last_post_ms_ = 0;
  bool has_run_ = false;
};

EngineImpl::EngineImpl(std::shared_ptr<const Model> model, const EngineOptions& options)
    : model_(std::move(model)) {
  max_batch_ = std::max(options.max_batch_size, 1);
  pool_ = std::make_unique<ThreadPool>(std::max(options.n_threads, 1));
  if (pool_->n_threads() < std::max(options.n_threads, 1)) {
    init_status_ = absl::ResourceExhaustedError(
        absl::StrCat("engine: the system started ", pool_->n_threads(), " of the ",
                     options.n_threads, " threads asked for (EngineOptions.n_threads)"));
    return;
  }
  if (model_ == nullptr) {
    init_status_ = absl::FailedPreconditionError("engine: no model loaded");
    return;
  }
  state_ = internal::FindModelState(model_.get());
  if (state_ == nullptr) {  // a Model that did not come from LoadModel
    auto created = internal::CreateModelState(model_, LoadOptions{});
    if (!created.ok()) {
      init_status_ = created.status();
      return;
    }
    state_ = std::move(*created);
  }
  hidden_ = model_->hidden_size();
  max_tokens_ = model_->max_tokens();
  sample_floats_ = int64_t{3} * model_->input_height() * model_->input_width();
  try {
    session_ = std::make_unique<Session>(*model_, max_batch_, pool_.get());
    if (max_batch_ > 1) {
      image_batch_.resize(max_batch_ * sample_floats_);
      if (!model_->vision_only()) rvp_batch_.resize(max_batch_ * sample_floats_);
    }
    text_batch_.resize(int64_t{max_batch_} * max_tokens_ * hidden_);
    text_mask_.resize(int64_t{max_batch_} * max_tokens_);
    encode_scratch_.resize(int64_t{max_tokens_} * hidden_);
    text_.reserve(max_batch_);
    detections_.reserve(300);
  } catch (const std::exception& e) {  // bad_alloc, length_error
    session_.reset();
    init_status_ = absl::ResourceExhaustedError(
        absl::StrCat("engine: cannot allocate for batches of ", max_batch_,
                     " (EngineOptions.max_batch_size): ", e.what()));
  }
}

PromptCacheStats EngineImpl::cache_stats() const {
  if (state_ == nullptr) return {};
  const auto c = state_->cache->counters();
  return {c.hits, c.misses, c.entries};
}

absl::StatusOr<tokenizer::Tokens> EngineImpl::EncodePrompt(std::string_view prompt) const {
  if (!init_status_.ok()) return init_status_;
  const internal::ModelState& st = *state_;
  const size_t n_chars = CodePoints(prompt);
  if (n_chars > st.options.max_prompt_chars) {
    return absl::InvalidArgumentError(absl::StrCat("prompt: ", n_chars,
                                                   " characters, more than the ",
                                                   st.options.max_prompt_chars, " allowed"));
  }
  auto tokens = st.tokenizer->Encode(prompt);
  if (!tokens.ok()) return tokens.status();
  // Blank: nothing the network could read. ALBERT's normalisation drops spaces and
  // combining marks; SentencePiece's own rule then drops C0 controls, DEL, zero-width
  // spaces and the like, leaving [CLS] [SEP] alone; NUL it keeps, as an unknown piece, so
  // a text of ASCII controls alone is blank too.
  const bool only_controls =
      std::all_of(tokens->normalized.begin(), tokens->normalized.end(),
                  [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; });
  if (only_controls || (tokens->ids.size() <= 2 && !tokens->truncated)) {
    return absl::InvalidArgumentError(
        "prompt: nothing left to read after normalisation (it holds only spaces, control, "
        "zero-width or combining characters)");
  }
  return tokens;
}

absl::StatusOr<PreparedSample> EngineImpl::Prepare(const GroundInput& input) const {
  if (!init_status_.ok()) return init_status_;
  const auto t0 = Clock::now();
  const internal::ModelState& st = *state_;
  PreparedSample s;
  // Prompt first: cheap checks before decoding the image.
  auto tokens = EncodePrompt(input.prompt);
  if (!tokens.ok()) return tokens.status();
  s.token_ids = std::move(tokens->ids);
  s.prompt_truncated = tokens->truncated;
  s.prompt = std::move(tokens->normalized);

  cv::Mat rgb, resized;
  try {
    if (auto status = pre::DecodeImage(input.image, st.options.max_image_pixels, &rgb);
        !status.ok()) {
      return status;
    }
    const pre::ResizeGeometry g = pre::ComputeGeometry(st.pre_config, rgb.cols, rgb.rows);
    s.original_width = rgb.cols;
    s.original_height = rgb.rows;
    s.image.resize(sample_floats_);
    st.normalizer->Run(rgb, g, &resized, s.image.data());
    // The colour check reads the frame as the model sees it (resized, unpadded), so its
    // cost does not grow with the camera's resolution.
    if (const post::ColorName c =
            input.map_colors ? post::ParseColor(s.prompt) : post::ColorName::kNone;
        c != post::ColorName::kNone)
      s.color_map = post::MapColor(resized.empty() ? rgb : resized, c, g.scale_x, g.scale_y);
    if (!model_->vision_only() || !input.points.empty()) {
      pre::RvpResult radar;
      if (!input.points.empty()) {
        if (auto status = pre::ValidateCalibration(input.calibration); !status.ok()) return status;
      }
      std::vector<float> map(sample_floats_);
      st.rvp->Build(input.points, input.calibration, g, map.data(), &radar);
      if (!model_->vision_only()) s.rvp = std::move(map);
      s.projected_points = std::move(radar.projected);
      s.points_dropped = radar.points_dropped;
    }
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("prepare: ", e.what()));
  }
  s.preprocess_ms = MsSince(t0);
  return s;
}

absl::Status EngineImpl::CheckSample(const PreparedSample& s, size_t i) const {
  const auto bad = [i](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("sample ", i, ": ", what));
  };
  if (static_cast<int64_t>(s.image.size()) != sample_floats_) {
    return bad(absl::StrCat("image: expected ", sample_floats_, " floats, got ", s.image.size()));
  }
  const int64_t rvp_expected = model_->vision_only() ? 0 : sample_floats_;
  if (static_cast<int64_t>(s.rvp.size()) != rvp_expected) {
    return bad(absl::StrCat("rvp: expected ", rvp_expected, " floats, got ", s.rvp.size()));
  }
  const int n = static_cast<int>(s.token_ids.size());
  if (n < 2 || n > max_tokens_) {
    return bad(absl::StrCat("token_ids: expected 2..", max_tokens_, " ids, got ", n));
  }
  for (int32_t id : s.token_ids) {
    if (id < 0 || id >= model_->vocab_size())
      return bad(absl::StrCat("token id ", id, " out of range"));
  }
  if (s.original_width <= 0 || s.original_height <= 0 || s.original_width > kMaxImageSide ||
      s.original_height > kMaxImageSide ||
      int64_t{s.original_width} * s.original_height > state_->options.max_image_pixels) {
    return bad(absl::StrCat("original size ", s.original_width, "x", s.original_height,
                            ": expected sides 1..", kMaxImageSide, " and at most ",
                            state_->options.max_image_pixels, " pixels"));
  }
  // The post-processing indexes pixels by them: what Prepare writes, in the frame.
  for (const PreparedSample::ProjectedPoint& p : s.projected_points) {
    if (!(p.u >= 0 && p.u < s.original_width && p.v >= 0 && p.v < s.original_height &&
          std::isfinite(p.range) && std::isfinite(p.velocity))) {
      return bad("projected_points: a point outside the frame or not finite");
    }
  }
  const post::ColorMap& m = s.color_map;
  if (m.width < 0 || m.height < 0 ||
      m.hits.size() != static_cast<size_t>(m.width) * static_cast<size_t>(m.height) ||
      (!m.empty() &&
       !(m.scale_x > 0 && m.scale_y > 0 && std::isfinite(m.scale_x) && std::isfinite(m.scale_y)))) {
    return bad("color_map: its size or scale does not match its pixels");
  }
  return absl::OkStatus();
}

absl::Status EngineImpl::GatherText(std::span<const PreparedSample> samples, int* l_max) {
  PromptCache& cache = *state_->cache;
  text_.clear();
  *l_max = 0;
  for (const PreparedSample& s : samples) {
    const int n = static_cast<int>(s.token_ids.size());
    std::shared_ptr<const TextFeatures> f = s.prompt.empty() ? nullptr : cache.Lookup(s.prompt);
    // The entry must be of these ids: a sample whose ids are not its prompt's (built or
    // edited by the caller) must not use, nor leave behind for others, wrong features.
    if (f != nullptr && (f->token_ids != s.token_ids || f->n_embd != hidden_)) f = nullptr;
    if (f == nullptr) {
      if (auto st = session_->EncodeText(s.token_ids.data(), n, encode_scratch_.data()); !st.ok()) {
        return st;
      }
      auto nf = std::make_shared<TextFeatures>();
      nf->n_embd = hidden_;
      nf->token_ids = s.token_ids;
      nf->data.assign(encode_scratch_.begin(), encode_scratch_.begin() + int64_t{n} * hidden_);
      if (!s.prompt.empty()) cache.Insert(s.prompt, nf);
      f = std::move(nf);
    }
    *l_max = std::max(*l_max, n);
    text_.push_back(std::move(f));
  }
  const int l = *l_max;
  for (size_t b = 0; b < text_.size(); ++b) {
    const TextFeatures& f = *text_[b];
    float* dst = text_batch_.data() + int64_t(b) * l * hidden_;
    std::memcpy(dst, f.data.data(), f.data.size() * sizeof(float));
    std::fill(dst + int64_t{f.n_tokens()} * hidden_, dst + int64_t{l} * hidden_, 0.0f);
    uint8_t* mask = text_mask_.data() + b * l;
    std::fill(mask, mask + f.n_tokens(), 1);
    std::fill(mask + f.n_tokens(), mask + l, 0);
  }
  return absl::OkStatus();
}

void EngineImpl::Postprocess(const PreparedSample& s, int b, const Session::Outputs& out,
                             const RunOptions& o, GroundOutput* r) {
  const pre::ResizeGeometry g =
      pre::ComputeGeometry(state_->pre_config, s.original_width, s.original_height);
  std::array<post::LevelView, 4> levels;
  for (int l = 0; l < 4; ++l) {
    const Tensor t = out.rec[l].Sample(b);
    levels[l] = {t.data(), static_cast<int>(t.c()), static_cast<int>(t.h()),
                 static_cast<int>(t.w())};
  }
  const float nms_iou =
      o.nms_iou_threshold > 0 ? o.nms_iou_threshold : model_->cfg().rec.nms_iou_threshold;
  const float min_score =
      o.score_threshold > 0 ? o.score_threshold : model_->cfg().rec.score_threshold;
  post::NestedSuppression nested = model_->cfg().rec.nested;
  if (!o.nested_suppression) nested.factor = 1;
  // The checks compare a box with the others (the nearest, the leftmost, the colour among
  // the candidates, the count), so they see the same pool of NMS survivors whatever the
  // request's max_targets, and the cut comes after them.
  const int pool = std::max(o.max_targets, kCheckedCandidates);
  boxes_.Decode(levels, model_->reg_max(), g, {min_score, nms_iou, pool, nested}, &detections_);
  const bool has_radar = !detections_.empty() && !s.projected_points.empty();
  const bool radar_by_mask = o.radar_region == RadarRegion::kMask;
  const bool need_mask = o.mask_mode != MaskMode::kNone || (has_radar && radar_by_mask);
  if (need_mask) {
    const Tensor seg = out.seg.Sample(b);
    const float threshold =
        o.mask_threshold > 0 ? o.mask_threshold : model_->cfg().res.mask_threshold;
    masks_.DecodeUnion(seg.data(), static_cast<int>(seg.c()), g, threshold);
  }
  if (o.mask_mode != MaskMode::kNone) r->mask = masks_.UnionRle();
  r->targets.resize(detections_.size());
  for (size_t i = 0; i < detections_.size(); ++i) {
    GroundedTarget& t = r->targets[i];
    t.box = detections_[i].box;
    t.score = detections_[i].score;
    if (has_radar) {
      const post::TargetRadar radar =
          radar_by_mask ? masks_.TargetRadarStats(t.box, s.projected_points)
                        : post::BoxRadarStats(t.box, s.projected_points, s.original_width,
                                              s.original_height, &radar_returns_);
      t.radar_point_count = radar.count;
      t.range_m = radar.range_m;
      t.radial_velocity_mps = radar.velocity_mps;
      t.radar_from_box = radar.from_box;
    }
  }
  if (!r->targets.empty()) ApplyPromptChecks(s, o, has_radar, min_score, r);
  if (r->targets.size() > static_cast<size_t>(o.max_targets)) r->targets.resize(o.max_targets);
  if (o.mask_mode == MaskMode::kPerTarget) {
    for (GroundedTarget& t : r->targets) t.mask = masks_.TargetRle(t.box);
  }
}

namespace {

// One check's verdicts on the targets, in their order: scores scaled, its flags set (a
// null flag: the check has no such verdict). Returns how many it lowered.
int ApplyVerdicts(const std::vector<post::CheckVerdict>& verdicts, bool GroundedTarget::*mismatch,
                  bool GroundedTarget::*outside_order, std::vector<GroundedTarget>* targets) {
  int lowered = 0;
  for (size_t i = 0; i < targets->size(); ++i) {
    GroundedTarget& t = (*targets)[i];
    t.score *= verdicts[i].factor;
    if (mismatch != nullptr) t.*mismatch = verdicts[i].mismatch;
    if (outside_order != nullptr) t.*outside_order = verdicts[i].outside_order;
    lowered += verdicts[i].factor < 1;
  }
  return lowered;
}

}  // namespace

// Scores scaled by the radar check's verdicts, then by the position check's (whose order
// candidates are chosen on the scores the radar check left), then by the colour check's
// (likewise), then by the count check's (on the scores all three left), re-sorted (stable:
// the network's order among equals) and cut at the score threshold again.
void EngineImpl::ApplyPromptChecks(const PreparedSample& s, const RunOptions& o, bool has_radar,
                                   float min_score, GroundOutput* r) {
  std::vector<GroundedTarget>& targets = r->targets;
  int radar_lowered = 0, position_lowered = 0, color_lowered = 0, count_lowered = 0;
  if (o.radar_check && has_radar) {
    if (const post::RadarConstraints c = post::ParseRadarConstraints(s.prompt); !c.empty()) {
      radar_answers_.clear();
      for (const GroundedTarget& t : targets)
        radar_answers_.push_back({t.score, t.radar_point_count, t.range_m, t.radial_velocity_mps});
      radar_lowered = ApplyVerdicts(
          post::CheckRadarAnswers(c, radar_answers_, model_->cfg().rec.radar_check),
          &GroundedTarget::radar_mismatch, &GroundedTarget::radar_outside_order, &targets);
    }
  }
  if (o.position_check) {
    if (const post::PositionConstraints c = post::ParsePositionConstraints(s.prompt); !c.empty()) {
      position_answers_.clear();
      for (const GroundedTarget& t : targets)
        position_answers_.push_back({t.score, t.box[0], t.box[2]});
      position_lowered = ApplyVerdicts(
          post::CheckPositions(c, position_answers_, static_cast<float>(s.original_width),
                               model_->cfg().rec.position_check),
          &GroundedTarget::position_mismatch, &GroundedTarget::position_outside_order, &targets);
    }
  }
  if (o.color_check && !s.color_map.empty()) {
    color_answers_.clear();
    for (const GroundedTarget& t : targets) color_answers_.push_back({t.score, t.box});
    color_lowered =
        ApplyVerdicts(post::CheckColors(s.color_map, color_answers_, model_->cfg().rec.color_check),
                      &GroundedTarget::color_mismatch, nullptr, &targets);
  }
  if (o.count_check) {
    if (const int k = post::ParseTargetCount(s.prompt);
        k > 0 && targets.size() > static_cast<size_t>(k)) {
      count_scores_.clear();
      for (const GroundedTarget& t : targets) count_scores_.push_back(t.score);
      count_lowered =
          ApplyVerdicts(post::CheckCount(k, count_scores_, model_->cfg().rec.count_check), nullptr,
                        &GroundedTarget::beyond_count, &targets);
    }
  }
  r->radar_check_lowered += radar_lowered;
  r->position_check_lowered += position_lowered;
  r->color_check_lowered += color_lowered;
  r->count_check_lowered += count_lowered;
  if (radar_lowered + position_lowered + color_lowered + count_lowered == 0) return;
  std::stable_sort(
      targets.begin(), targets.end(),
      [](const GroundedTarget& a, const GroundedTarget& b) { return a.score > b.score; });
  std::erase_if(targets, [min_score](const GroundedTarget& t) { return !(t.score > min_score); });
}

absl::StatusOr<std::vector<GroundOutput>> EngineImpl::Run(std::span<const PreparedSample> samples,
                                                          std::span<const RunOptions> options) {
  if (!init_status_.ok()) return init_status_;
  if (samples.empty()) return std::vector<GroundOutput>();
  if (static_cast<int>(samples.size()) > max_batch_) {
    return absl::InvalidArgumentError(absl::StrCat(
        "batch of ", samples.size(), " samples, more than max_batch_size ", max_batch_));
  }
  if (options.size() != samples.size() && options.size() != 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("expected 1 or ", samples.size(), " RunOptions, got ", options.size()));
  }
  for (size_t i = 0; i < samples.size(); ++i) {
    if (auto s = CheckSample(samples[i], i); !s.ok()) return s;
    if (i < options.size()) {
      if (auto s = CheckOptions(options[i]); !s.ok()) return s;
    }
  }
  try {
    const auto t0 = Clock::now();
    const int batch = static_cast<int>(samples.size());
    int l_max = 0;
    if (auto s = GatherText(samples, &l_max); !s.ok()) return s;
    last_text_ms_ = MsSince(t0);
    const float* image = samples[0].image.data();
    const float* rvp = model_->vision_only() ? nullptr : samples[0].rvp.data();
    if (batch > 1) {  // stack; a single sample is used in place
      for (int b = 0; b < batch; ++b) {
        std::memcpy(image_batch_.data() + b * sample_floats_, samples[b].image.data(),
                    sample_floats_ * sizeof(float));
        if (rvp != nullptr) {
          std::memcpy(rvp_batch_.data() + b * sample_floats_, samples[b].rvp.data(),
                      sample_floats_ * sizeof(float));
        }
      }
      image = image_batch_.data();
      if (rvp != nullptr) rvp = rvp_batch_.data();
    }
    Session::Outputs out;
    if (auto s = session_->Forward(batch, image, rvp, text_batch_.data(), text_mask_.data(), l_max,
                                   &out);
        !s.ok()) {
      return s;
    }
    const double inference_ms = MsSince(t0);
    const auto t_post = Clock::now();
    std::vector<GroundOutput> results(batch);
    for (int b = 0; b < batch; ++b) {
      const auto t1 = Clock::now();
      const RunOptions& o = options.size() == 1 ? options[0] : options[b];
      Postprocess(samples[b], b, out, o, &results[b]);
      results[b].prompt_truncated = samples[b].prompt_truncated;
      results[b].points_dropped = samples[b].points_dropped;
      results[b].preprocess_ms = samples[b].preprocess_ms;
      results[b].inference_ms = inference_ms;
      results[b].postprocess_ms = MsSince(t1);
    }
    text_.clear();
    last_post_ms_ = MsSince(t_post);
    has_run_ = true;
    return results;
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("engine run: ", e.what()));
  }
}

std::vector<ModuleTime> EngineImpl::last_run_times() const {
  std::vector<ModuleTime> out;
  if (!has_run_ || session_ == nullptr) return out;
  out.push_back({"text", last_text_ms_});
  for (const ModuleTiming& t : session_->timings()) out.push_back({t.name, t.ms});
  out.push_back({"postprocess", last_post_ms_});
  return out;
}

// ---------------------------------------------------------------------------------------

absl::StatusOr<std::shared_ptr<const Model>> LoadModel(const std::string& path,
                                                       const LoadOptions& options) {
  if (options.max_image_pixels <= 0) {
    return absl::InvalidArgumentError("LoadOptions.max_image_pixels: expected > 0");
  }
  auto model = Model::Load(path);
  if (!model.ok()) return model.status();
  auto state = internal::CreateModelState(std::move(*model), options);
  if (!state.ok()) return state.status();
  const Model* raw = (*state)->model.get();
  return std::shared_ptr<const Model>(std::move(*state), raw);
}

const ModelInfo& GetModelInfo(const Model& model) {
  static const ModelInfo* const kEmpty = new ModelInfo();
  auto state = internal::FindModelState(&model);
  // The state outlives this call only through the caller's model: the reference stays
  // valid while the model (which owns the state) lives.
  return state != nullptr ? state->info : *kEmpty;
}

absl::StatusOr<Calibration> MakeCalibration(std::span<const double> intrinsics,
                                            std::span<const double> radar_to_camera) {
  return pre::MakeCalibration(intrinsics, radar_to_camera);
}

Engine::Engine(std::shared_ptr<const Model> model, const EngineOptions& options)
    : impl_(std::make_unique<EngineImpl>(std::move(model), options)) {}
Engine::~Engine() = default;

absl::StatusOr<PreparedSample> Engine::Prepare(const GroundInput& input) const {
  return impl_->Prepare(input);
}
absl::Status Engine::CheckPrompt(std::string_view prompt) const {
  return impl_->EncodePrompt(prompt).status();
}
absl::StatusOr<std::vector<GroundOutput>> Engine::Run(std::span<const PreparedSample> samples,
                                                      const RunOptions& options) {
  return impl_->Run(samples, std::span<const RunOptions>(&options, 1));
}
absl::StatusOr<std::vector<GroundOutput>> Engine::Run(std::span<const PreparedSample> samples,
                                                      std::span<const RunOptions> options) {
  return impl_->Run(samples, options);
}
const ModelInfo& Engine::info() const { return impl_->info(); }
std::vector<ModuleTime> Engine::last_run_times() const { return impl_->last_run_times(); }
PromptCacheStats Engine::prompt_cache_stats() const { return impl_->cache_stats(); }
int Engine::max_batch_size() const { return impl_->max_batch_size(); }

}  // namespace potamoi::engine
