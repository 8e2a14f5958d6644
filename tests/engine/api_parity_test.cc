// End to end: Engine (Prepare + batched Run) against the reference's fixtures
// (tools/reference/fixtures.py, generated at test time): preprocessed tensors, token ids,
// boxes after NMS and the union masks.
#include <cmath>

#include "data/rle.h"
#include "engine/api/engine.h"
#include "gtest/gtest.h"
#include "tests/engine/api_test_util.h"

namespace potamoi::engine {
namespace {

using ::potamoi::engine::testing::Fixtures;
using ::potamoi::engine::testing::ReadFile;

class ApiParity : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fx_ = new Fixtures();
    if (!fx_->ok()) return;
    auto m = LoadModel(fx_->path("model.safetensors"), {});
    load_status_ = new absl::Status(m.status());
    if (m.ok()) model_ = new std::shared_ptr<const Model>(*m);
  }
  static void TearDownTestSuite() {
    delete model_;
    delete load_status_;
    delete fx_;
  }
  void SetUp() override {
    ASSERT_TRUE(fx_->ok()) << "tools/reference/fixtures.py failed";
    ASSERT_TRUE(load_status_->ok()) << *load_status_;
  }

  // Sample b's inputs as the daemon would pass them.
  struct Input {
    std::string png;
    std::vector<RadarPoint> points;
    Calibration calib;
    std::string prompt;
  };
  static Input MakeInput(int b) {
    Input in;
    in.png = ReadFile(fx_->path("image" + std::to_string(b) + ".png"));
    const std::string key = "radar" + std::to_string(b);
    const auto pts = fx_->inputs.Values<float>(key + ".points");
    for (size_t i = 0; i + 5 <= pts.size(); i += 5) {
      in.points.push_back({pts[i], pts[i + 1], pts[i + 2], pts[i + 3], pts[i + 4], -1});
    }
    in.calib = *MakeCalibration(fx_->inputs.Values<double>(key + ".projection"),
                                fx_->inputs.Values<double>(key + ".t_camera_radar"));
    in.prompt = fx_->index["prompts"][b].get<std::string>();
    return in;
  }
  static GroundInput View(const Input& in) {
    GroundInput g;
    g.image = {PixelFormat::kEncoded,
               {reinterpret_cast<const uint8_t*>(in.png.data()), in.png.size()}};
    g.points = in.points;
    g.calibration = in.calib;
    g.prompt = in.prompt;
    return g;
  }
  static RunOptions Options(int b) {
    const auto& p = fx_->index["decode"][b];
    RunOptions o;
    o.score_threshold = p["score_thr"].get<float>();
    o.nms_iou_threshold = p["iou_thr"].get<float>();
    o.max_targets = p["max_det"].get<int>();
    o.mask_mode = MaskMode::kPerTarget;
    o.radar_check = false;  // the reference decodes the network's scores; the checks are ours
    o.position_check = false;
    o.color_check = false;
    o.count_check = false;
    return o;
  }
  static void ExpectMatchesReference(const GroundOutput& out, int b) {
    const auto ref = fx_->outputs.Values<float>("decode" + std::to_string(b) + ".boxes");
    const auto ref_scores = fx_->outputs.Values<float>("decode" + std::to_string(b) + ".scores");
    ASSERT_EQ(out.targets.size() * 4, ref.size()) << "sample " << b;
    double worst = 0;
    for (size_t i = 0; i < out.targets.size(); ++i) {
      for (int k = 0; k < 4; ++k) {
        const double r = ref[i * 4 + k], got = out.targets[i].box[k];
        const double err = std::abs(got - r) / std::max(1.0, std::abs(r));
        worst = std::max(worst, err);
        EXPECT_LE(err, 1e-3) << "sample " << b << " target " << i << " coord " << k << ": " << got
                             << " vs " << r;
      }
      EXPECT_NEAR(out.targets[i].score, ref_scores[i], 1e-3) << "sample " << b << " target " << i;
    }
    const auto ref_mask = fx_->outputs.Values<uint8_t>("decode" + std::to_string(b) + ".mask");
    const auto mask = data::DecodeMask(out.mask);
    ASSERT_EQ(mask.size(), ref_mask.size()) << "sample " << b;
    size_t equal = 0;
    for (size_t i = 0; i < mask.size(); ++i) equal += (mask[i] != 0) == (ref_mask[i] != 0);
    const double frac = double(equal) / mask.size();
    EXPECT_GE(frac, 0.999) << "sample " << b;
    std::printf(
        "[parity] sample %d: %zu boxes, worst relative box error %.3g, mask pixels equal %.5f%%\n",
        b, out.targets.size(), worst, 100 * frac);
  }

  static inline Fixtures* fx_ = nullptr;
  static inline std::shared_ptr<const Model>* model_ = nullptr;
  static inline absl::Status* load_status_ = nullptr;
};

TEST_F(ApiParity, PrepareMatchesReferenceInputs) {
  Engine engine(*model_, {});
  const auto image = fx_->inputs.Values<float>("input.image");
  const auto rvp = fx_->inputs.Values<float>("input.rvp");
  const auto ids = fx_->inputs.Values<int64_t>("input.ids");
  const size_t per = image.size() / 2, l = ids.size() / 2;
  for (int b = 0; b < 2; ++b) {
    const Input in = MakeInput(b);
    auto s = engine.Prepare(View(in));
    ASSERT_TRUE(s.ok()) << s.status();
    EXPECT_EQ(s->image, std::vector<float>(image.begin() + b * per, image.begin() + (b + 1) * per));
    EXPECT_EQ(s->rvp, std::vector<float>(rvp.begin() + b * per, rvp.begin() + (b + 1) * per));
    std::vector<int32_t> want;
    for (size_t i = 0; i < l && (i == 0 || ids[b * l + i] != 0); ++i)
      want.push_back(int32_t(ids[b * l + i]));
    EXPECT_EQ(s->token_ids, want) << "sample " << b;
    EXPECT_EQ(s->prompt_truncated, fx_->index["truncated"][b].get<bool>());
    EXPECT_EQ(s->projected_points.size() + s->points_dropped, in.points.size());
  }
}

TEST_F(ApiParity, BatchedRunMatchesReference) {
  Engine engine(*model_, {.n_threads = 2, .max_batch_size = 2});
  std::vector<Input> inputs = {MakeInput(0), MakeInput(1)};
  std::vector<PreparedSample> samples;
  for (const Input& in : inputs) {
    auto s = engine.Prepare(View(in));
    ASSERT_TRUE(s.ok()) << s.status();
    samples.push_back(std::move(*s));
  }
  const std::vector<RunOptions> options = {Options(0), Options(1)};
  auto out = engine.Run(samples, options);
  ASSERT_TRUE(out.ok()) << out.status();
  ASSERT_EQ(out->size(), 2u);
  for (int b = 0; b < 2; ++b) {
    ExpectMatchesReference((*out)[b], b);
    for (const auto& t : (*out)[b].targets) {
      EXPECT_EQ(t.mask.height, samples[b].original_height);
      EXPECT_LE(t.mask.Area(), (*out)[b].mask.Area());
    }
  }
  // The same prompts again: the text comes from the prompt cache, the result is the same.
  const auto before = engine.prompt_cache_stats();
  auto again = engine.Run(samples, options);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(engine.prompt_cache_stats().hits, before.hits + 2);
  for (int b = 0; b < 2; ++b) ExpectMatchesReference((*again)[b], b);
  EXPECT_FALSE(engine.last_run_times().empty());
}

TEST_F(ApiParity, SingleSampleRunsMatchReference) {
  // Batch 1: the text is padded to this prompt only (not to the longest of the fixture).
  Engine engine(*model_, {.n_threads = 1, .max_batch_size = 1});
  for (int b = 0; b < 2; ++b) {
    auto s = engine.Prepare(View(MakeInput(b)));
    ASSERT_TRUE(s.ok()) << s.status();
    auto out = engine.Run({&*s, 1}, Options(b));
    ASSERT_TRUE(out.ok()) << out.status();
    ExpectMatchesReference((*out)[0], b);
  }
}

TEST_F(ApiParity, EnginesOnOneModelShareThePromptCache) {
  Engine a(*model_, {}), b(*model_, {});
  auto s = a.Prepare(View(MakeInput(0)));
  ASSERT_TRUE(s.ok());
  s->prompt = "a prompt only this test uses";
  const auto before = a.prompt_cache_stats();
  ASSERT_TRUE(a.Run({&*s, 1}, RunOptions{}).ok());
  ASSERT_TRUE(b.Run({&*s, 1}, RunOptions{}).ok());
  const auto after = b.prompt_cache_stats();
  EXPECT_EQ(after.misses, before.misses + 1);
  EXPECT_EQ(after.hits, before.hits + 1);
  EXPECT_EQ(a.info().name, b.info().name);
  EXPECT_EQ(GetModelInfo(**model_).input_width, 128);
  EXPECT_GT(a.info().macs_per_sample, 0u);
}

}  // namespace
}  // namespace potamoi::engine
