// Model loading (config validation, corrupt and mismatched files, F16), Session argument
// checks, the arena's zero-allocation steady state, and module costs against the
// reference's counter. Uses a `tiny` model written by tests/engine/engine_fixtures.py.
#include "engine/model/model.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "engine/model/config.h"
#include "engine/weights/reader.h"
#include "engine/weights/writer.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/engine/model_rewrite.h"
#include "tests/engine/safetensors_test_util.h"

namespace potamoi::engine {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string SourceDir() {
  const char* s = std::getenv("POTAMOI_SOURCE_DIR");
  return s ? s : ".";
}

std::string Root() {
  const char* d = std::getenv("POTAMOI_FIXTURE_DIR");
  return (fs::path(d ? d : fs::temp_directory_path().string()) / "model_test").string();
}

std::string ReadText(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

class ModelTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!fs::exists(Root() + "/tiny/model.safetensors")) {
      const std::string cmd = "/usr/bin/python3 '" + SourceDir() +
                              "/tests/engine/engine_fixtures.py' --out '" + Root() +
                              "' --variants tiny,tiny_vision > '" + Root() + ".log' 2>&1";
      fs::create_directories(Root());
      ok_ = std::system(cmd.c_str()) == 0;
    } else {
      ok_ = true;
    }
  }
  void SetUp() override {
    ASSERT_TRUE(ok_) << "tests/engine/engine_fixtures.py failed, see " << Root() << ".log";
  }
  std::string ModelPath(const std::string& v = "tiny") const {
    return Root() + "/" + v + "/model.safetensors";
  }

  // Rewrites the tiny model through `edit` (tensors as F32 unless to_f16) into a new file.
  std::string Rewrite(const std::string& tag,
                      const std::function<void(WeightWriter&, const WeightFile&)>& edit,
                      bool to_f16 = false, bool copy_all = true,
                      const std::function<bool(const std::string&)>& keep = nullptr) {
    const std::string path = Root() + "/" + tag + ".safetensors";
    EXPECT_TRUE(testing::RewriteModel(ModelPath(), path, edit,
                                      {.to_f16 = to_f16, .copy_tensors = copy_all, .keep = keep})
                    .ok());
    return path;
  }

  static bool ok_;
};
bool ModelTest::ok_ = false;

TEST(ModelConfig, ParsesEveryReferenceConfig) {
  for (const auto& entry : fs::directory_iterator(SourceDir() + "/tools/reference/configs")) {
    auto cfg = ParseModelConfig(ReadText(entry.path().string()));
    EXPECT_TRUE(cfg.ok()) << entry.path() << ": " << cfg.status();
  }
}

TEST(ModelConfig, RejectsUnknownMissingAndIllTypedKeys) {
  const std::string text = ReadText(SourceDir() + "/tools/reference/configs/nano.json");
  auto base = nlohmann::json::parse(text);
  auto j = base;
  j["image_encoder"]["dropout"] = 0.1;
  auto s = ParseModelConfig(j).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("'image_encoder.dropout'"));
  j = base;
  j["extra"] = 1;
  EXPECT_THAT(std::string(ParseModelConfig(j).status().message()),
              HasSubstr("unknown config key(s) 'extra'"));
  j = base;
  j["pan"].erase("p5");
  EXPECT_THAT(std::string(ParseModelConfig(j).status().message()),
              HasSubstr("missing config key 'pan.p5'"));
  j = base;
  j["max_tokens"] = "50";
  EXPECT_THAT(std::string(ParseModelConfig(j).status().message()),
              HasSubstr("'max_tokens': expected int"));
  j = base;
  j["mhsca"]["mode"] = "mhlca";
  EXPECT_EQ(ParseModelConfig(j).status().code(), absl::StatusCode::kInvalidArgument);
  j = base;
  j["mhsca"]["heads"] = {3, 3, 3};  // does not divide 32
  EXPECT_EQ(ParseModelConfig(j).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseModelConfig(std::string("{not json")).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// Values a model file could carry to wrap, stall or exhaust the engine are refused at load.
TEST(ModelConfig, RejectsValuesOutOfRange) {
  const auto base =
      nlohmann::json::parse(ReadText(SourceDir() + "/tools/reference/configs/nano.json"));
  const auto message = [&](auto mutate) {
    auto j = base;
    mutate(j);
    const absl::Status s = ParseModelConfig(j).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    return std::string(s.message());
  };
  using J = nlohmann::json;
  EXPECT_THAT(message([](J& j) {
                j["input_size"] = {4294967680u, 640};
              }),
              HasSubstr("'input_size': 4294967680 is out of range"));
  EXPECT_THAT(message([](J& j) { j["image_encoder"]["layers"][3] = 4294967297u; }),
              HasSubstr("'image_encoder.layers': 4294967297 is out of range"));
  EXPECT_THAT(message([](J& j) { j["input_size"] = {8192, 640}; }), HasSubstr("up to 4096"));
  EXPECT_THAT(message([](J& j) { j["text_encoder"]["num_hidden_layers"] = 100'000'000; }),
              HasSubstr("num_hidden_layers' must be at most 64"));
  EXPECT_THAT(message([](J& j) { j["mhsca"]["agent_size"] = 1'000'000; }),
              HasSubstr("'mhsca.agent_size' must be in [1, 64]"));
  // 4 * (2^30 + 16) wraps to 64, the shipped box conv's rows: caught before the shapes.
  EXPECT_THAT(message([](J& j) { j["rec_head"]["reg_max"] = 1073741840; }),
              HasSubstr("'rec_head.reg_max' must be in [1, 64]"));
  EXPECT_THAT(message([](J& j) {
                j["res_head"]["cm_bins"] = {1, 2, 100'000};
              }),
              HasSubstr("cm_bins entries must be in [1, 64]"));
  EXPECT_THAT(message([](J& j) { j["res_head"]["num_classes"] = 300; }),
              HasSubstr("res_head.num_classes must be at most 255"));
  EXPECT_THAT(message([](J& j) { j["text_encoder"]["layer_norm_eps"] = -1; }),
              HasSubstr("layer_norm_eps' must be positive"));
  EXPECT_THAT(message([](J& j) { j["image_encoder"]["mlp_ratio"] = 1e300; }),
              HasSubstr("'image_encoder.mlp_ratio': 1e+300 is not a finite float"));
  EXPECT_THAT(message([](J& j) { j["rvp_norm"]["mean"][2] = 1e300; }),
              HasSubstr("'rvp_norm.mean[2]': not a finite float: 1e+300"));
  EXPECT_THAT(message([](J& j) {
                j["name"] = J::parse(std::string(100'000, '[') + std::string(100'000, ']'));
              }),
              HasSubstr("'name': expected str, got a list of 1 entries, nested"));
}

// The optional threshold keys a calibration writes into a model's config: absent, each
// takes its documented default; present, it must be a number in its range.
struct OptionalThresholdKey {
  std::string section, key;
  float (*read)(const ModelConfig&);
  float absent;
  std::vector<double> good, bad;
  std::string range;
};

TEST(ModelConfig, ThresholdKeysAreOptionalAndChecked) {
  const std::vector<OptionalThresholdKey> keys = {
      {"res_head",
       "mask_threshold",
       [](const ModelConfig& c) { return c.res.mask_threshold; },
       0.5f,  // the argmax
       {0.3},
       {0.0, 1.0, -0.2, 1.5},
       "(0, 1)"},
      {"rec_head",
       "nms_iou_threshold",
       [](const ModelConfig& c) { return c.rec.nms_iou_threshold; },
       0.7f,  // YOLOv8's
       {0.45, 1.0},
       {0.0, -0.2, 1.5},
       "(0, 1]"},
      {"rec_head",
       "score_threshold",
       [](const ModelConfig& c) { return c.rec.score_threshold; },
       0.25f,  // YOLOv8's
       {0.1, 0.001},
       {0.0, 1.0, -0.1},
       "(0, 1)"},
  };
  const auto base =
      nlohmann::json::parse(ReadText(SourceDir() + "/tools/reference/configs/nano.json"));
  for (const OptionalThresholdKey& k : keys) {
    SCOPED_TRACE(k.section + "." + k.key);
    auto cfg = ParseModelConfig(base);
    ASSERT_TRUE(cfg.ok()) << cfg.status();
    EXPECT_EQ(k.read(*cfg), k.absent);
    auto j = base;
    for (const double good : k.good) {
      j[k.section][k.key] = good;
      cfg = ParseModelConfig(j);
      ASSERT_TRUE(cfg.ok()) << cfg.status();
      EXPECT_FLOAT_EQ(k.read(*cfg), static_cast<float>(good));
    }
    const std::string name = "'" + k.section + "." + k.key + "'";
    for (const double bad : k.bad) {
      j[k.section][k.key] = bad;
      EXPECT_THAT(std::string(ParseModelConfig(j).status().message()),
                  HasSubstr(name + " must be in " + k.range))
          << bad;
    }
    j[k.section][k.key] = "0.3";
    EXPECT_THAT(std::string(ParseModelConfig(j).status().message()),
                HasSubstr(name + ": expected float"));
  }
}

TEST(ModelConfig, ArwChannelWeightsAreOptionalAndChecked) {
  auto base = nlohmann::json::parse(ReadText(SourceDir() + "/tools/reference/configs/nano.json"));
  auto cfg = ParseModelConfig(base);
  ASSERT_TRUE(cfg.ok()) << cfg.status();
  EXPECT_EQ(cfg->radar.arw_channel_weights, "softmax");  // absent: the paper's
  auto j = base;
  j["radar_encoder"]["arw_channel_weights"] = "scaled_softmax";
  cfg = ParseModelConfig(j);
  ASSERT_TRUE(cfg.ok()) << cfg.status();
  EXPECT_EQ(cfg->radar.arw_channel_weights, "scaled_softmax");
  j["radar_encoder"]["arw_channel_weights"] = "sigmoid";
  EXPECT_THAT(std::string(ParseModelConfig(j).status().message()),
              HasSubstr("'radar_encoder.arw_channel_weights': expected one of [softmax, "
                        "scaled_softmax], got 'sigmoid'"));
}

TEST_F(ModelTest, LoadsAndDescribesTheModel) {
  auto m = Model::Load(ModelPath());
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ((*m)->name(), "tiny");
  EXPECT_EQ((*m)->version(), "engine-fixture-tiny");
  EXPECT_EQ((*m)->input_height(), 128);
  EXPECT_EQ((*m)->max_tokens(), 50);
  EXPECT_EQ((*m)->hidden_size(), 32);
  EXPECT_EQ((*m)->rec_channels(), 65);
  EXPECT_FALSE((*m)->vision_only());
  EXPECT_GT((*m)->tokenizer_model().size(), 1000u);
  EXPECT_EQ((*m)->config()["name"], "tiny");
}

TEST_F(ModelTest, CostsMatchTheReferenceCounter) {
  for (const std::string v : {"tiny", "tiny_vision"}) {
    auto m = Model::Load(ModelPath(v));
    ASSERT_TRUE(m.ok()) << m.status();
    const auto ref = nlohmann::json::parse(ReadText(Root() + "/" + v + "/costs.json"));
    uint64_t params = 0, macs = 0;
    for (const ModuleStats& s : (*m)->module_stats()) {
      ASSERT_TRUE(ref["macs"].contains(s.name)) << v << " " << s.name;
      EXPECT_EQ(s.macs, ref["macs"][s.name].get<uint64_t>()) << v << " MACs of " << s.name;
      EXPECT_EQ(s.parameters, ref["params"][s.name].get<uint64_t>())
          << v << " params of " << s.name;
    }
    for (auto& [k, val] : ref["macs"].items()) macs += val.get<uint64_t>();
    for (auto& [k, val] : ref["params"].items()) params += val.get<uint64_t>();
    EXPECT_EQ((*m)->total_macs(), macs) << v;
    EXPECT_EQ((*m)->total_parameters(), params) << v;
    EXPECT_EQ((*m)->module_stats().size(), ref["macs"].size()) << v;
  }
}

// potamoi-engine-info prints the same per-module costs as the reference counter.
TEST_F(ModelTest, InfoToolAgreesWithTheReferenceCounter) {
  const char* bin = std::getenv("POTAMOI_BINARY_DIR");
  if (bin == nullptr) GTEST_SKIP() << "POTAMOI_BINARY_DIR not set";
  const std::string tool = std::string(bin) + "/engine/tools/potamoi-engine-info";
  if (!fs::exists(tool)) GTEST_SKIP() << tool << " not built";
  const std::string json_path = Root() + "/info.json";
  ASSERT_EQ(std::system(("'" + tool + "' '" + ModelPath() + "' > '" + json_path + "'").c_str()), 0);
  const auto info = nlohmann::json::parse(ReadText(json_path));
  const auto ref = nlohmann::json::parse(ReadText(Root() + "/tiny/costs.json"));
  ASSERT_EQ(info["modules"].size(), ref["macs"].size());
  for (const auto& m : info["modules"]) {
    const std::string name = m["name"];
    EXPECT_EQ(m["macs"].get<uint64_t>(), ref["macs"][name].get<uint64_t>()) << name;
    EXPECT_EQ(m["parameters"].get<uint64_t>(), ref["params"][name].get<uint64_t>()) << name;
  }
  EXPECT_EQ(info["config"]["name"], "tiny");
  EXPECT_EQ(info["name"], "tiny");
}

TEST_F(ModelTest, MissingFileIsNotFound) {
  EXPECT_EQ(Model::Load(Root() + "/nope.safetensors").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ModelTest, TruncatedHeaderIsDataLoss) {
  const std::string bytes = ReadText(ModelPath());
  const std::string path = Root() + "/truncated.safetensors";
  std::ofstream(path, std::ios::binary) << bytes.substr(0, 200);
  EXPECT_EQ(Model::Load(path).status().code(), absl::StatusCode::kDataLoss);
  std::ofstream(path, std::ios::binary)
      << bytes.substr(0, bytes.size() - 100);  // data cut: offsets out of range
  const auto s = Model::Load(path).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(s.message()), HasSubstr("out of range"));
}

TEST_F(ModelTest, BadHeaderJsonIsDataLoss) {
  std::string bytes = ReadText(ModelPath());
  bytes[8] = '[';
  bytes[9] = '{';
  const std::string path = Root() + "/badjson.safetensors";
  std::ofstream(path, std::ios::binary) << bytes;
  EXPECT_EQ(Model::Load(path).status().code(), absl::StatusCode::kDataLoss);
}

TEST_F(ModelTest, MissingTensorIsInvalidArgument) {
  const std::string path = Rewrite(
      "missing", [](WeightWriter&, const WeightFile&) {}, false, true,
      [](const std::string& n) { return n != "pan.p3.0.bias"; });
  const auto s = Model::Load(path).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("'pan.p3.0.bias'"));
}

TEST_F(ModelTest, WrongShapeIsInvalidArgument) {
  const std::string path = Rewrite("shape", [](WeightWriter& w, const WeightFile&) {
    std::vector<float> v(16 * 8 * 3 * 3, 0.1f);
    w.AddF32("rad.stages.1.2.weight", {16, 8, 3, 1}, std::span<const float>(v.data(), 16 * 8 * 3));
  });
  const auto s = Model::Load(path).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()),
              HasSubstr("'rad.stages.1.2.weight': expected [16, 8, 3, 3], got [16, 8, 3, 1]"));
}

TEST_F(ModelTest, UnusedTensorIsInvalidArgument) {
  const std::string path = Rewrite("unused", [](WeightWriter& w, const WeightFile&) {
    const float one = 1;
    w.AddF32("img.stages.0.blocks.9.mixer.weight", {1}, std::span<const float>(&one, 1));
  });
  const auto s = Model::Load(path).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("img.stages.0.blocks.9.mixer.weight"));
}

TEST_F(ModelTest, UnknownConfigKeyIsInvalidArgument) {
  const std::string path = Rewrite("cfgkey", [](WeightWriter& w, const WeightFile& src) {
    auto j = nlohmann::json::parse(src.metadata().at("config"));
    j["rec_head"]["anchors"] = 3;
    w.SetMetadata("config", j.dump());
  });
  const auto s = Model::Load(path).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("'rec_head.anchors'"));
}

TEST_F(ModelTest, OutOfRangeMlpRatioIsInvalidArgument) {
  // 1e10 used to pass (> 0) and overflow int when the hidden width was computed.
  const std::string path = Rewrite("mlpratio", [](WeightWriter& w, const WeightFile& src) {
    auto j = nlohmann::json::parse(src.metadata().at("config"));
    j["image_encoder"]["mlp_ratio"] = 1e10;
    w.SetMetadata("config", j.dump());
  });
  const auto s = Model::Load(path).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("'image_encoder.mlp_ratio' must be in (0, 16]"));
}

TEST_F(ModelTest, ConfigDisagreeingWithTensorsIsInvalidArgument) {
  const std::string path = Rewrite("cfgwidth", [](WeightWriter& w, const WeightFile& src) {
    auto j = nlohmann::json::parse(src.metadata().at("config"));
    j["pan"]["p4"] = 48;
    w.SetMetadata("config", j.dump());
  });
  EXPECT_EQ(Model::Load(path).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(ModelTest, WrongFormatIsDataLoss) {
  const std::string path = Rewrite(
      "format", [](WeightWriter& w, const WeightFile&) { w.SetMetadata("format", "gguf"); });
  EXPECT_EQ(Model::Load(path).status().code(), absl::StatusCode::kDataLoss);
}

// Runs the model once on fixed pseudo-random inputs; returns seg logits.
std::vector<float> RunOnce(const Model& m, int threads, Session* reuse = nullptr) {
  const int h = m.input_height(), w = m.input_width(), l = 9, batch = 2;
  std::vector<float> image(batch * 3 * h * w), rvp(image.size());
  for (size_t i = 0; i < image.size(); ++i) {
    image[i] = std::sin(0.37f * i);
    rvp[i] = i % 17 == 0 ? 5.0f + std::cos(0.1f * i) : 0.0f;
  }
  ThreadPool pool(threads);
  Session local(m, batch, &pool);
  Session& s = reuse ? *reuse : local;
  std::vector<int32_t> ids = {2, 10, 11, 12, 13, 14, 15, 16, 3};
  std::vector<float> text(batch * l * m.hidden_size());
  EXPECT_TRUE(s.EncodeText(ids.data(), l, text.data()).ok());
  std::copy_n(text.begin(), l * m.hidden_size(), text.begin() + l * m.hidden_size());
  std::vector<uint8_t> mask(batch * l, 1);
  mask[l + 8] = 0;
  Session::Outputs out;
  EXPECT_TRUE(s.Forward(batch, image.data(), m.vision_only() ? nullptr : rvp.data(), text.data(),
                        mask.data(), l, &out)
                  .ok());
  return std::vector<float>(out.seg.data(), out.seg.data() + out.seg.numel());
}

TEST_F(ModelTest, F16ModelMatchesF32) {
  const std::string path = Rewrite(
      "f16", [](WeightWriter&, const WeightFile&) {}, /*to_f16=*/true);
  auto m16 = Model::Load(path);
  ASSERT_TRUE(m16.ok()) << m16.status();
  auto m32 = Model::Load(ModelPath());
  ASSERT_TRUE(m32.ok());
  const auto a = RunOnce(**m32, 1), b = RunOnce(**m16, 1);
  double max_ref = 0, max_diff = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    max_ref = std::max(max_ref, std::fabs(static_cast<double>(a[i])));
    max_diff = std::max(max_diff, std::fabs(static_cast<double>(a[i]) - b[i]));
  }
  EXPECT_GT(max_diff, 0.0);  // really converted
  EXPECT_LT(max_diff, 2e-2 * max_ref);
}

// A deployment that copies a new model over the file in place (cp new model.safetensors)
// must not change, or kill, a model already loaded from it: the file is read, not mapped.
TEST_F(ModelTest, ModelFileOverwrittenInPlaceDoesNotAffectTheLoadedModel) {
  const std::string path = Root() + "/overwritten.safetensors";
  fs::copy_file(ModelPath(), path, fs::copy_options::overwrite_existing);
  auto loaded = Model::Load(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  auto pristine = Model::Load(ModelPath());
  ASSERT_TRUE(pristine.ok()) << pristine.status();
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);  // same inode, cut to 0 bytes
    f << "not a model any more";
  }
  const std::span<const uint8_t> tokenizer = (*loaded)->tokenizer_model();
  const std::span<const uint8_t> expected = (*pristine)->tokenizer_model();
  ASSERT_EQ(tokenizer.size(), expected.size());
  EXPECT_TRUE(std::equal(tokenizer.begin(), tokenizer.end(), expected.begin()));
  EXPECT_EQ(RunOnce(**loaded, 1), RunOnce(**pristine, 1));
}

TEST_F(ModelTest, ThreadCountDoesNotChangeResults) {
  auto m = Model::Load(ModelPath());
  ASSERT_TRUE(m.ok());
  const auto a = RunOnce(**m, 1), b = RunOnce(**m, 3);
  for (size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(a[i], b[i], 1e-5f * (1 + std::fabs(a[i]))) << i;
}

TEST_F(ModelTest, ArenaStopsAllocatingAfterWarmUp) {
  auto m = Model::Load(ModelPath());
  ASSERT_TRUE(m.ok());
  ThreadPool pool(2);
  Session s(**m, 2, &pool);
  RunOnce(**m, 2, &s);
  RunOnce(**m, 2, &s);
  const uint64_t warm = s.scratch_heap_allocations();
  const size_t bytes = s.scratch_bytes();
  for (int i = 0; i < 3; ++i) RunOnce(**m, 2, &s);
  EXPECT_EQ(s.scratch_heap_allocations(), warm);
  EXPECT_EQ(s.scratch_bytes(), bytes);
  EXPECT_FALSE(s.timings().empty());
}

TEST_F(ModelTest, SessionRejectsBadArguments) {
  auto m = Model::Load(ModelPath());
  ASSERT_TRUE(m.ok());
  auto mv = Model::Load(ModelPath("tiny_vision"));
  ASSERT_TRUE(mv.ok()) << mv.status();
  Session s(**m, 2, nullptr), sv(**mv, 2, nullptr);
  const int hw = 128 * 128;
  std::vector<float> image(3 * 3 * hw), text(3 * 4 * 32);
  std::vector<uint8_t> mask(3 * 4, 1), empty(3 * 4, 0);
  Session::Outputs out;
  const auto code = [](const absl::Status& st) { return st.code(); };
  EXPECT_EQ(code(s.Forward(3, image.data(), image.data(), text.data(), mask.data(), 4, &out)),
            absl::StatusCode::kInvalidArgument);  // batch > max
  EXPECT_EQ(code(s.Forward(1, image.data(), nullptr, text.data(), mask.data(), 4, &out)),
            absl::StatusCode::kInvalidArgument);  // fusion model without radar
  EXPECT_EQ(code(sv.Forward(1, image.data(), image.data(), text.data(), mask.data(), 4, &out)),
            absl::StatusCode::kInvalidArgument);  // radar to a vision-only model
  EXPECT_EQ(code(s.Forward(1, image.data(), image.data(), text.data(), empty.data(), 4, &out)),
            absl::StatusCode::kInvalidArgument);  // no real token
  EXPECT_EQ(code(s.Forward(1, image.data(), image.data(), text.data(), mask.data(), 51, &out)),
            absl::StatusCode::kInvalidArgument);  // longer than max_tokens
  EXPECT_TRUE(sv.Forward(1, image.data(), nullptr, text.data(), mask.data(), 4, &out).ok());
  std::vector<int32_t> ids = {2, 199, 200, 3};
  std::vector<float> enc(4 * 32);
  EXPECT_EQ(code(s.EncodeText(ids.data(), 4, enc.data())),
            absl::StatusCode::kInvalidArgument);  // id >= vocab
  EXPECT_EQ(code(s.EncodeText(ids.data(), 0, enc.data())), absl::StatusCode::kInvalidArgument);
  ids[2] = 5;
  EXPECT_TRUE(s.EncodeText(ids.data(), 4, enc.data()).ok());
}

}  // namespace
}  // namespace potamoi::engine
