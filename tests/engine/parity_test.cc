// Parity of the C++ engine with the PyTorch reference, module by module and end to end.
//
// Fixtures are generated at test time (never committed) into $POTAMOI_FIXTURE_DIR:
//   reference/  tools/reference/fixtures.py (the `tiny` config, the reference's own
//               fixture set; inputs from real images, radar and prompts)
//   engine/     tests/engine/engine_fixtures.py (tiny, tiny_mhca, tiny_vision,
//               tiny_arw_scaled, tiny_wide, nano; random inputs, with prompts of length max_tokens,
//               7 and 2)
// Criterion: max |engine - reference| <= 1e-4 * max |reference| per tensor (text-token
// tensors compared on real tokens only, since padding rows are meaningless).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "engine/model/model.h"
#include "gtest/gtest.h"
#include "tests/engine/safetensors_test_util.h"

namespace potamoi::engine {
namespace {

namespace fs = std::filesystem;
using testing::RawTensor;
using testing::ReadSafetensors;

constexpr double kTolerance = 1e-4;

std::string FixtureRoot() {
  const char* d = std::getenv("POTAMOI_FIXTURE_DIR");
  return d ? d : (fs::temp_directory_path() / "potamoi_fixtures").string();
}
std::string SourceDir() {
  const char* s = std::getenv("POTAMOI_SOURCE_DIR");
  return s ? s : ".";
}

// Generates both fixture sets once per test binary run (if missing).
class FixtureEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    const std::string root = FixtureRoot();
    fs::create_directories(root);
    if (!fs::exists(root + "/reference/index.json")) {
      const std::string cmd = "/usr/bin/python3 '" + SourceDir() +
                              "/tools/reference/fixtures.py' --out '" + root + "/reference' > '" +
                              root + "/reference.log' 2>&1";
      reference_ok_ = std::system(cmd.c_str()) == 0;
    } else {
      reference_ok_ = true;
    }
    if (!fs::exists(root + "/engine/nano/outputs.safetensors")) {
      const std::string cmd = "/usr/bin/python3 '" + SourceDir() +
                              "/tests/engine/engine_fixtures.py' --out '" + root + "/engine' > '" +
                              root + "/engine.log' 2>&1";
      engine_ok_ = std::system(cmd.c_str()) == 0;
    } else {
      engine_ok_ = true;
    }
  }
  static bool reference_ok_, engine_ok_;
};
bool FixtureEnvironment::reference_ok_ = false;
bool FixtureEnvironment::engine_ok_ = false;

struct Fixture {
  std::shared_ptr<const Model> model;
  std::map<std::string, RawTensor> inputs, outputs;
};

Fixture LoadFixture(const std::string& dir) {
  Fixture f;
  auto m = Model::Load(dir + "/model.safetensors");
  EXPECT_TRUE(m.ok()) << m.status();
  if (m.ok()) f.model = *m;
  f.inputs = ReadSafetensors(dir + "/inputs.safetensors");
  f.outputs = ReadSafetensors(dir + "/outputs.safetensors");
  return f;
}

// max |got - want| / max |want| over the given index set (all when rows is empty).
double RelativeError(const float* got, const std::vector<float>& want,
                     const std::vector<int64_t>& index) {
  double max_ref = 0, max_diff = 0;
  for (int64_t i : index) {
    max_ref = std::max(max_ref, static_cast<double>(std::fabs(want[i])));
    const double d = std::fabs(static_cast<double>(got[i]) - want[i]);
    max_diff = std::isnan(d) ? INFINITY : std::max(max_diff, d);
  }
  return max_ref > 0 ? max_diff / max_ref : max_diff;
}

struct Captured {
  Shape shape;
  std::vector<float> data;
};

// Copies token rows of a [B, L, D] tensor (engine length l) into reference layout [B, Lref, D].
std::vector<float> ExpandTokens(const Captured& c, int64_t lref) {
  const int64_t b = c.shape[0], l = c.shape[1], d = c.shape[2];
  std::vector<float> out(b * lref * d, 0.0f);
  for (int64_t s = 0; s < b; ++s)
    for (int64_t t = 0; t < std::min(l, lref); ++t)
      std::copy_n(c.data.begin() + (s * l + t) * d, d, out.begin() + (s * lref + t) * d);
  return out;
}

struct ParityResult {
  std::map<std::string, double> errors;  // tap -> relative error
};

// Runs EncodeText per prompt (unpadded) and Forward on the padded batch with `threads`,
// comparing every tap the reference wrote.
ParityResult RunParity(const Fixture& f, int threads, const std::string& label) {
  ParityResult result;
  const Model& model = *f.model;
  const auto& ids_t = f.inputs.at("input.ids");
  const auto& mask_t = f.inputs.at("input.mask");
  const int64_t batch = ids_t.shape[0], lref = ids_t.shape[1], hidden = model.hidden_size();
  const std::vector<int64_t> ids = ids_t.AsInt(), mask = mask_t.AsInt();
  std::vector<int> lengths(batch, 0);
  for (int64_t b = 0; b < batch; ++b)
    for (int64_t t = 0; t < lref; ++t) lengths[b] += mask[b * lref + t] != 0;
  const int l_max = *std::max_element(lengths.begin(), lengths.end());

  ThreadPool pool(threads);
  Session session(model, static_cast<int>(batch), &pool);
  // Text: one prompt at a time, unpadded, then padded to the longest prompt.
  std::vector<float> text(batch * l_max * hidden, 0.0f);
  std::vector<uint8_t> text_mask(batch * l_max, 0);
  for (int64_t b = 0; b < batch; ++b) {
    std::vector<int32_t> one(ids.begin() + b * lref, ids.begin() + b * lref + lengths[b]);
    EXPECT_TRUE(session.EncodeText(one.data(), lengths[b], text.data() + b * l_max * hidden).ok());
    for (int t = 0; t < lengths[b]; ++t) text_mask[b * l_max + t] = 1;
  }
  std::vector<int64_t> real_rows;  // indices into the reference [B, Lref, D] layout
  auto token_index = [&](int64_t d) {
    std::vector<int64_t> idx;
    for (int64_t b = 0; b < batch; ++b)
      for (int t = 0; t < lengths[b]; ++t)
        for (int64_t e = 0; e < d; ++e) idx.push_back((b * lref + t) * d + e);
    return idx;
  };
  {
    const std::vector<float> want = f.outputs.at("txt.hidden").AsFloat();
    Captured c{{batch, l_max, hidden}, text};
    const std::vector<float> got = ExpandTokens(c, lref);
    result.errors["txt.hidden"] = RelativeError(got.data(), want, token_index(hidden));
  }

  std::map<std::string, Captured> taps;
  session.set_debug_hook([&](std::string_view name, const Tensor& t) {
    Captured c{t.shape(), std::vector<float>(t.numel())};
    for (int64_t b = 0; b < t.n(); ++b)
      std::copy_n(t.sample_data(b), t.sample_numel(), c.data.begin() + b * t.sample_numel());
    taps[std::string(name)] = std::move(c);
  });
  std::vector<float> image = f.inputs.at("input.image").AsFloat(), rvp;
  if (!model.vision_only()) rvp = f.inputs.at("input.rvp").AsFloat();
  Session::Outputs out;
  const absl::Status st =
      session.Forward(static_cast<int>(batch), image.data(), rvp.empty() ? nullptr : rvp.data(),
                      text.data(), text_mask.data(), l_max, &out);
  EXPECT_TRUE(st.ok()) << st;
  if (!st.ok()) return result;
  for (const auto& [name, ref] : f.outputs) {
    if (name.rfind("decode", 0) == 0 || name == "txt.hidden") continue;
    auto it = taps.find(name);
    if (it == taps.end()) {
      ADD_FAILURE() << label << ": engine produced no tap '" << name << "'";
      continue;
    }
    const std::vector<float> want = ref.AsFloat();
    if (ref.shape.size() == 3 && ref.shape[1] == lref &&
        it->second.shape[1] == l_max) {  // K/V taps
      const std::vector<float> got = ExpandTokens(it->second, lref);
      result.errors[name] = RelativeError(got.data(), want, token_index(ref.shape[2]));
      continue;
    }
    EXPECT_EQ(static_cast<int64_t>(it->second.data.size()), ref.numel()) << label << " " << name;
    if (static_cast<int64_t>(it->second.data.size()) != ref.numel()) continue;
    std::vector<int64_t> all(ref.numel());
    for (int64_t i = 0; i < ref.numel(); ++i) all[i] = i;
    result.errors[name] = RelativeError(it->second.data.data(), want, all);
  }
  // The Outputs views agree with the taps they alias.
  EXPECT_EQ(out.rec[0].shape(), taps.at("rec0").shape);
  EXPECT_EQ(out.seg.shape(), taps.at("seg").shape);
  return result;
}

void ExpectParity(const std::string& dir, const std::string& label) {
  const Fixture f = LoadFixture(dir);
  ASSERT_NE(f.model, nullptr);
  ASSERT_FALSE(f.outputs.empty()) << dir;
  for (int threads : {1, 2}) {
    const ParityResult r = RunParity(f, threads, label);
    double worst = 0;
    std::string worst_name;
    for (const auto& [name, err] : r.errors) {
      EXPECT_LE(err, kTolerance) << label << " (" << threads << " threads): tap '" << name
                                 << "' rel err " << err;
      if (err >= worst) {
        worst = err;
        worst_name = name;
      }
    }
    std::printf("[parity] %-12s threads=%d taps=%zu worst=%.3g (%s) seg=%.3g rec0=%.3g\n",
                label.c_str(), threads, r.errors.size(), worst, worst_name.c_str(),
                r.errors.count("seg") ? r.errors.at("seg") : -1.0,
                r.errors.count("rec0") ? r.errors.at("rec0") : -1.0);
  }
}

// A fixture script that fails is a failure, not a skip: the scripts are ours, and their
// Python packages are installed by scripts/setup.
::testing::AssertionResult FixturesMade(bool ok, const char* script, const char* log) {
  if (ok) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << script << " failed, see " << FixtureRoot() << "/" << log;
}
::testing::AssertionResult EngineFixturesMade() {
  return FixturesMade(FixtureEnvironment::engine_ok_, "tests/engine/engine_fixtures.py",
                      "engine.log");
}

TEST(Parity, ReferenceFixturesTiny) {
  ASSERT_TRUE(FixturesMade(FixtureEnvironment::reference_ok_, "tools/reference/fixtures.py",
                           "reference.log"));
  ExpectParity(FixtureRoot() + "/reference", "ref-tiny");
}

class EngineFixtures : public ::testing::TestWithParam<std::string> {};

TEST_P(EngineFixtures, MatchesReference) {
  ASSERT_TRUE(EngineFixturesMade());
  ExpectParity(FixtureRoot() + "/engine/" + GetParam(), GetParam());
}

INSTANTIATE_TEST_SUITE_P(Variants, EngineFixtures,
                         ::testing::Values("tiny", "tiny_mhca", "tiny_vision", "tiny_arw_scaled",
                                           "tiny_wide", "nano"));

// Each sample alone gives the same heads as inside the batch.
TEST(Parity, BatchOfOneMatchesBatch) {
  ASSERT_TRUE(EngineFixturesMade());
  const Fixture f = LoadFixture(FixtureRoot() + "/engine/tiny_wide");
  ASSERT_NE(f.model, nullptr);
  const Model& m = *f.model;
  const auto& ids_t = f.inputs.at("input.ids");
  const int64_t batch = ids_t.shape[0], lref = ids_t.shape[1], hidden = m.hidden_size();
  const std::vector<int64_t> ids = ids_t.AsInt();
  std::vector<float> text(batch * lref * hidden);
  std::vector<uint8_t> mask(batch * lref);
  const std::vector<int64_t> mk = f.inputs.at("input.mask").AsInt();
  for (int64_t i = 0; i < batch * lref; ++i) mask[i] = static_cast<uint8_t>(mk[i]);
  ThreadPool pool(2);
  Session session(m, static_cast<int>(batch), &pool);
  std::vector<int32_t> ids32(ids.begin(), ids.end());
  ASSERT_TRUE(session
                  .EncodeTextBatch(static_cast<int>(batch), ids32.data(), mask.data(),
                                   static_cast<int>(lref), text.data())
                  .ok());
  const std::vector<float> image = f.inputs.at("input.image").AsFloat(),
                           rvp = f.inputs.at("input.rvp").AsFloat();
  Session::Outputs all;
  ASSERT_TRUE(session
                  .Forward(static_cast<int>(batch), image.data(), rvp.data(), text.data(),
                           mask.data(), static_cast<int>(lref), &all)
                  .ok());
  std::vector<std::vector<float>> seg_all(batch);
  for (int64_t b = 0; b < batch; ++b)
    seg_all[b].assign(all.seg.sample_data(b), all.seg.sample_data(b) + all.seg.sample_numel());
  const int64_t img_sz = image.size() / batch;
  for (int64_t b = 0; b < batch; ++b) {
    Session::Outputs one;
    ASSERT_TRUE(session
                    .Forward(1, image.data() + b * img_sz, rvp.data() + b * img_sz,
                             text.data() + b * lref * hidden, mask.data() + b * lref,
                             static_cast<int>(lref), &one)
                    .ok());
    double max_ref = 0, max_diff = 0;
    for (int64_t i = 0; i < one.seg.numel(); ++i) {
      max_ref = std::max(max_ref, std::fabs(static_cast<double>(seg_all[b][i])));
      max_diff =
          std::max(max_diff, std::fabs(static_cast<double>(one.seg.data()[i]) - seg_all[b][i]));
    }
    EXPECT_LE(max_diff, 1e-5 * max_ref) << "sample " << b;
  }
}

}  // namespace
}  // namespace potamoi::engine

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::AddGlobalTestEnvironment(new potamoi::engine::FixtureEnvironment());
  return RUN_ALL_TESTS();
}
