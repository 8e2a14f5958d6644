#include "server/testing/fake_backend.h"

#include <algorithm>
#include <string_view>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "data/image_header.h"

namespace potamoi::server {
namespace {

void SleepMs(double ms) {
  if (ms > 0) absl::SleepFor(absl::Microseconds(static_cast<int64_t>(ms * 1000)));
}

bool LooksLikeImage(std::span<const uint8_t> b) {
  return data::HasPngOrJpegSignature({reinterpret_cast<const char*>(b.data()), b.size()});
}

// libpng, behind the engine's decoder, fails on a PNG cut short of its IEND chunk, after
// the header checks have passed: the fake fails it in Prepare too.
bool IsPngCutShort(std::span<const uint8_t> b) {
  const std::string_view s(reinterpret_cast<const char*>(b.data()), b.size());
  // A PNG ends with its IEND chunk: length 0, "IEND", CRC.
  return s.starts_with("\x89PNG") && (s.size() < 12 || s.substr(s.size() - 8, 4) != "IEND");
}

}  // namespace

absl::StatusOr<FakeBackendOptions> ParseFakeModelSpec(const std::string& spec,
                                                      FakeBackendOptions o) {
  if (spec == "fake") return o;
  if (spec.rfind("fake:", 0) != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "potamoi-server-fake: --model must be 'fake[:key=value,...]', got '", spec, "'"));
  }
  for (absl::string_view kv : absl::StrSplit(spec.substr(5), ',', absl::SkipEmpty())) {
    std::pair<std::string, std::string> p = absl::StrSplit(kv, absl::MaxSplits('=', 1));
    double v = 0;
    if (!absl::SimpleAtod(p.second, &v) || v < 0) {
      return absl::InvalidArgumentError(absl::StrCat("fake model: bad value in '", kv, "'"));
    }
    if (p.first == "batch_ms") {
      o.batch_ms = v;
    } else if (p.first == "sample_ms") {
      o.sample_ms = v;
    } else if (p.first == "prep_ms") {
      o.prep_ms = v;
    } else if (p.first == "load_ms") {
      o.load_ms = v;
    } else if (p.first == "instances" && v >= 1) {
      o.instances = static_cast<int>(v);
    } else {
      return absl::InvalidArgumentError(absl::StrCat("fake model: unknown key in '", kv, "'"));
    }
  }
  return o;
}

FakeBackend::FakeBackend(const FakeBackendOptions& options) : options_(options) {
  info_.name = "fake";
  info_.version = "fake-1";
  info_.config_json = "{\"name\":\"fake\"}";
  info_.input_width = 640;
  info_.input_height = 640;
  info_.max_tokens = 32;
  info_.score_threshold = 0.3f;  // not the 0.25 default: tests can tell which one applies
  info_.parameters = 1'000'000;
  info_.macs_per_sample = 2'000'000'000;
  info_.modules = {{"vision", 800'000, 1'500'000'000}, {"text", 200'000, 500'000'000}};
}

absl::StatusOr<engine::PreparedSample> FakeBackend::Prepare(const engine::GroundInput& in) const {
  ++prepares_started_;
  engine::PreparedSample s;
  if (in.image.format == engine::PixelFormat::kEncoded) {
    if (!LooksLikeImage(in.image.bytes)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "image: not a PNG or JPEG file (", in.image.bytes.size(), " bytes, bad signature)"));
    }
    if (IsPngCutShort(in.image.bytes)) {
      return absl::InvalidArgumentError("image: corrupt JPEG/PNG data (decoding failed)");
    }
    s.original_width = 640;
    s.original_height = 480;
  } else {
    s.original_width = in.image.width;
    s.original_height = in.image.height;
  }
  if (absl::Status s = CheckPrompt(in.prompt); !s.ok()) return s;
  SleepMs(options_.prep_ms);
  s.prompt = in.prompt;
  s.token_ids = {2, 100, 3};
  s.points_dropped = 0;
  {
    absl::MutexLock lock(&mu_);
    if (prompts_.insert(in.prompt).second) {
      ++cache_.misses;
    } else {
      ++cache_.hits;
    }
    cache_.entries = prompts_.size();
  }
  return s;
}

absl::StatusOr<std::vector<engine::GroundOutput>> FakeBackend::Run(
    int instance, std::span<const engine::PreparedSample> samples,
    std::span<const engine::RunOptions> options) {
  if (instance < 0 || instance >= options_.instances) {
    return absl::InternalError(absl::StrCat("fake backend: no instance ", instance));
  }
  if (samples.size() > static_cast<size_t>(options_.max_batch_size) ||
      samples.size() != options.size()) {
    return absl::InternalError("fake backend: bad batch");
  }
  {
    absl::MutexLock lock(&mu_);
    batches_started_.fetch_add(1);
    mu_.Await(absl::Condition(
        +[](bool* held) { return !*held; }, &held_));
  }
  for (const auto& s : samples) {
    if (s.prompt == kFakeFailingPrompt) return absl::InternalError("fake backend: a failing batch");
  }
  const absl::Time start = absl::Now();
  SleepMs(options_.batch_ms + options_.sample_ms * samples.size());
  const double ms = absl::ToDoubleMilliseconds(absl::Now() - start);
  std::vector<engine::GroundOutput> out(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    const int w = s.original_width, h = s.original_height;
    engine::GroundedTarget t;
    t.box = {w * 0.25f, h * 0.25f, w * 0.75f, h * 0.75f};
    t.score = 0.9f;
    data::RleMask background{h, w, {static_cast<uint32_t>(w * h)}};
    if (options[i].mask_mode == engine::MaskMode::kPerTarget) t.mask = background;
    const float min_score =
        options[i].score_threshold > 0 ? options[i].score_threshold : info_.score_threshold;
    if (options[i].max_targets > 0 && t.score >= min_score) {
      out[i].targets.push_back(t);
    }
    if (options[i].mask_mode != engine::MaskMode::kNone) out[i].mask = background;
    out[i].prompt_truncated = false;
    out[i].inference_ms = ms;
    out[i].postprocess_ms = 0.01;
  }
  return out;
}

absl::Status FakeBackend::CheckPrompt(std::string_view prompt) const {
  if (prompt.empty()) return absl::InvalidArgumentError("prompt: empty");
  const bool readable = std::any_of(prompt.begin(), prompt.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u >= 0x20 && u != 0x7f;
  });
  if (!readable) return absl::InvalidArgumentError("prompt: nothing left to read (fake backend)");
  return absl::OkStatus();
}

engine::PromptCacheStats FakeBackend::prompt_cache_stats() const {
  absl::MutexLock lock(&mu_);
  return cache_;
}

void FakeBackend::Hold() {
  absl::MutexLock lock(&mu_);
  held_ = true;
}

void FakeBackend::Release() {
  absl::MutexLock lock(&mu_);
  held_ = false;
}

void FakeBackend::AwaitBatchesStarted(int n) const {
  auto reached = [this, n] { return batches_started_.load() >= n; };
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(&reached));
}

// The fake is what potamoi-server-fake links as its backend.
absl::StatusOr<std::unique_ptr<InferenceBackend>> CreateBackend(const ServerConfig& config) {
  FakeBackendOptions defaults;
  defaults.instances = config.instances;
  defaults.max_batch_size = config.max_batch_size;
  auto options =
      ParseFakeModelSpec(config.model_path.empty() ? "fake" : config.model_path, defaults);
  if (!options.ok()) return options.status();
  SleepMs(options->load_ms);
  return std::make_unique<FakeBackend>(*options);
}

}  // namespace potamoi::server
