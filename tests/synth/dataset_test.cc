// potamoi-synth's output on disk, read back with data::DatasetReader.
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "data/dataset_io.h"
#include "gtest/gtest.h"
#include "tools/synth/dataset_gen.h"
#include "tools/synth/query_eval.h"
#include "tools/synth/stats.h"

namespace potamoi::synth {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("potamoi_synth_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

std::map<std::string, std::string> ReadTree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    files[fs::relative(e.path(), root).string()] = ss.str();
  }
  return files;
}

GenerateOptions Options(const fs::path& out, int n, int threads) {
  GenerateOptions g;
  g.out = out;
  g.num_samples = n;
  g.threads = threads;
  g.synth.seed = 5;
  g.synth.width = 320;
  g.synth.height = 180;
  return g;
}

TEST(GenerateDataset, BytesIndependentOfThreads) {
  const fs::path a = TempDir("det_a"), b = TempDir("det_b");
  ASSERT_TRUE(GenerateDataset(Options(a, 16, 1)).ok());
  ASSERT_TRUE(GenerateDataset(Options(b, 16, 3)).ok());
  const auto fa = ReadTree(a), fb = ReadTree(b);
  EXPECT_EQ(fa.size(), 16u * 4 + 4);  // image, radar, calib, annotation; json + 3 splits
  ASSERT_EQ(fa.size(), fb.size());
  for (const auto& [name, bytes] : fa) {
    ASSERT_TRUE(fb.count(name)) << name;
    EXPECT_TRUE(bytes == fb.at(name)) << name << " differs";
  }
  fs::remove_all(a);
  fs::remove_all(b);
}

// --train-only moves every sample to the train split; frames, radar and calibrations stay.
TEST(GenerateDataset, TrainOnlyChangesOnlyTheSplits) {
  const fs::path usual = TempDir("split_usual"), train = TempDir("split_train");
  ASSERT_TRUE(GenerateDataset(Options(usual, 24, 2)).ok());
  GenerateOptions g = Options(train, 24, 2);
  g.train_only = true;
  ASSERT_TRUE(GenerateDataset(g).ok());
  absl::StatusOr<data::DatasetReader> r = data::DatasetReader::Open(train);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->ids(data::Split::kTrain).size(), 24u);
  EXPECT_TRUE(r->ids(data::Split::kVal).empty());
  EXPECT_TRUE(r->ids(data::Split::kTest).empty());
  for (const std::string& id : r->ids(data::Split::kTrain)) {
    absl::StatusOr<data::Annotation> a = r->ReadAnnotation(id);
    ASSERT_TRUE(a.ok()) << a.status();
    EXPECT_EQ(a->split, data::Split::kTrain) << id;
  }
  const auto fu = ReadTree(usual), ft = ReadTree(train);
  ASSERT_EQ(fu.size(), ft.size());
  for (const auto& [name, bytes] : fu) {
    ASSERT_TRUE(ft.count(name)) << name;
    if (name.rfind("image/", 0) == 0 || name.rfind("radar/", 0) == 0 ||
        name.rfind("calib/", 0) == 0) {
      EXPECT_TRUE(bytes == ft.at(name)) << name << " differs";
    }
  }
  fs::remove_all(usual);
  fs::remove_all(train);
}

TEST(GenerateDataset, RejectsBadOptions) {
  GenerateOptions g = Options(TempDir("bad"), 0, 1);
  EXPECT_EQ(GenerateDataset(g).code(), absl::StatusCode::kInvalidArgument);
  g.num_samples = 2;
  g.jpeg_quality = 0;
  EXPECT_EQ(GenerateDataset(g).code(), absl::StatusCode::kInvalidArgument);
}

class WrittenDataset : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(TempDir("ds200"));
    ASSERT_TRUE(GenerateDataset(Options(*root_, 200, 2)).ok());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static fs::path* root_;
};
fs::path* WrittenDataset::root_ = nullptr;

// Every written query, re-evaluated over the written objects, gives the written targets.
TEST_F(WrittenDataset, QueriesReEvaluateToTargets) {
  absl::StatusOr<data::DatasetReader> r = data::DatasetReader::Open(*root_);
  ASSERT_TRUE(r.ok()) << r.status();
  int n = 0, radar_only = 0;
  for (data::Split split : {data::Split::kTrain, data::Split::kVal, data::Split::kTest}) {
    for (const std::string& id : r->ids(split)) {
      absl::StatusOr<data::Annotation> a = r->ReadAnnotation(id);
      ASSERT_TRUE(a.ok()) << a.status();
      ASSERT_TRUE(a->query.has_value()) << id;
      EXPECT_EQ(a->split, split) << id;
      std::vector<int> ids;
      for (const data::Target& t : a->targets) ids.push_back(t.instance);
      EXPECT_EQ(EvaluateQuery(*a->query, a->objects), ids) << id << ": " << a->prompt;
      EXPECT_EQ(data::Union([&] {
                  std::vector<data::RleMask> m;
                  for (const data::Target& t : a->targets) m.push_back(t.mask);
                  return m;
                }()),
                a->mask)
          << id;
      radar_only += IsRadarOnly(*a->query, a->objects);
      ++n;
    }
  }
  EXPECT_EQ(n, 200);
  EXPECT_GE(radar_only, 70) << "radar-only queries: " << radar_only << " of 200";
}

TEST_F(WrittenDataset, SplitProportions) {
  absl::StatusOr<data::DatasetReader> r = data::DatasetReader::Open(*root_);
  ASSERT_TRUE(r.ok()) << r.status();
  const std::array<int, 3> want = SplitCounts(200);
  EXPECT_EQ(r->ids(data::Split::kTrain).size(), static_cast<size_t>(want[0]));
  EXPECT_EQ(r->ids(data::Split::kVal).size(), static_cast<size_t>(want[1]));
  EXPECT_EQ(r->ids(data::Split::kTest).size(), static_cast<size_t>(want[2]));
  EXPECT_EQ(r->info().generator, kGeneratorName);
  EXPECT_EQ(r->info().num_samples, 200);
}

TEST_F(WrittenDataset, RadarFilesReadBack) {
  absl::StatusOr<data::DatasetReader> r = data::DatasetReader::Open(*root_);
  ASSERT_TRUE(r.ok()) << r.status();
  absl::StatusOr<data::Sample> s = r->ReadSample(r->ids(data::Split::kTrain).front());
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->image.cols, 320);
  EXPECT_GT(s->radar.size(), 20u);
  const Scene again = GenerateScene(Options(*root_, 200, 1).synth, std::stoul(s->annotation.frame));
  EXPECT_EQ(s->radar, again.radar);
  EXPECT_EQ(s->calibration, again.calibration);
}

TEST_F(WrittenDataset, StatsMatchTheFiles) {
  absl::StatusOr<DatasetStats> st = ComputeStats(*root_);
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->num_samples, 200);
  int per_prompt = 0, patterns = 0;
  for (const auto& [k, v] : st->targets_per_prompt) {
    EXPECT_GE(k, 1);
    EXPECT_LE(k, 15);
    per_prompt += v;
  }
  for (const auto& [k, v] : st->sentence_patterns) patterns += v;
  EXPECT_EQ(per_prompt, 200);
  EXPECT_EQ(patterns, 200);
  EXPECT_GE(st->min_words, 2);
  EXPECT_LE(st->max_words, 40);
  EXPECT_EQ(st->splits.at("val"), SplitCounts(200)[1]);
  EXPECT_GT(st->mean_radar_points, 50);
  const std::string text = FormatStatsText(*st);
  for (const char* heading :
       {"targets per prompt", "referred categories", "sentence patterns", "query types",
        "prompt length", "waterways", "lighting", "splits", "radar-only queries"}) {
    EXPECT_NE(text.find(heading), std::string::npos) << heading;
  }
  const nlohmann::ordered_json j = StatsToJson(*st);
  EXPECT_EQ(j["num_samples"], 200);
  EXPECT_EQ(j["radar_only"], st->radar_only);
}

}  // namespace
}  // namespace potamoi::synth
