// client_eval against the Python reference (tools/reference/potamoi_ref/metrics.py) on
// the same dataset and predictions file: a seeded random dataset (tied scores, jittered
// boxes around every IoU threshold, >100 detections, missing and extra predictions,
// null masks) is written with data::DatasetWriter, scored here and by
// `/usr/bin/python3 -c "...metrics.score_predictions..."`, and every figure compared.
// Skips when the Python implementation or NumPy is not available.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "client/eval/evaluator.h"
#include "client/eval/predictions.h"
#include "data/dataset_io.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "opencv2/core.hpp"

namespace potamoi::client::eval {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

constexpr int kH = 48, kW = 64;

data::RleMask BoxMask(const std::array<float, 4>& b) {
  std::vector<uint8_t> px(kH * kW, 0);
  for (int y = static_cast<int>(b[1]); y < static_cast<int>(b[3]); ++y) {
    for (int x = static_cast<int>(b[0]); x < static_cast<int>(b[2]); ++x) px[y * kW + x] = 1;
  }
  return data::EncodeMask(px.data(), kH, kW);
}

std::array<float, 4> RandomBox(std::mt19937& rng) {
  std::uniform_int_distribution<int> x(0, kW - 8), y(0, kH - 8), w(4, 24), h(4, 20);
  const float x1 = x(rng), y1 = y(rng);
  return {x1, y1, std::min<float>(kW, x1 + w(rng)), std::min<float>(kH, y1 + h(rng))};
}

// Writes a dataset of `n` samples (all in val) under `root`; returns the annotations.
std::vector<data::Annotation> WriteDataset(const fs::path& root, int n, std::mt19937& rng) {
  data::DatasetInfo info;
  info.image_width = kW;
  info.image_height = kH;
  auto writer = data::DatasetWriter::Create(root, info);
  EXPECT_TRUE(writer.ok()) << writer.status();
  const cv::Mat black(kH, kW, CV_8UC3, cv::Scalar(0, 0, 0));
  data::Calibration calib;
  calib.projection = {50, 0, 32, 0, 0, 50, 24, 0, 0, 0, 1, 0};
  std::vector<data::Annotation> out;
  for (int i = 0; i < n; ++i) {
    char frame[16];
    std::snprintf(frame, sizeof(frame), "%06d", i / 3);
    if (i % 3 == 0) {
      EXPECT_TRUE(writer->WriteFrame(frame, black, 90, {}, calib).ok());
    }
    data::Annotation a;
    a.id = std::string(frame) + "_" + std::to_string(i % 3);
    a.frame = frame;
    a.split = data::Split::kVal;
    a.prompt = "the boats";
    a.sentence_pattern = static_cast<data::SentencePattern>(rng() % 4);
    a.query_type = static_cast<data::QueryType>(rng() % 4);
    a.waterway = static_cast<data::Waterway>(rng() % 4);
    a.image_height = kH;
    a.image_width = kW;
    const int n_targets = static_cast<int>(rng() % 4);  // 0..3
    std::vector<data::RleMask> masks;
    for (int t = 0; t < n_targets; ++t) {
      data::Target tg;
      tg.instance = t;
      tg.box = RandomBox(rng);
      tg.mask = BoxMask(tg.box);
      tg.box = data::BoundingBox(tg.mask);
      masks.push_back(tg.mask);
      a.targets.push_back(tg);
    }
    a.mask = masks.empty() ? BoxMask({0, 0, 0, 0}) : data::Union(masks);
    absl::Status s = writer->WriteSample(a);
    EXPECT_TRUE(s.ok()) << s;
    out.push_back(a);
  }
  EXPECT_TRUE(writer->Finish().ok());
  return out;
}

std::vector<Prediction> RandomPredictions(const std::vector<data::Annotation>& anns,
                                          std::mt19937& rng) {
  std::uniform_real_distribution<double> jitter(-3, 3), unit(0, 1);
  std::vector<Prediction> out;
  for (size_t i = 0; i < anns.size(); ++i) {
    if (i % 17 == 5) continue;  // missing prediction
    Prediction p;
    p.id = anns[i].id;
    for (const data::Target& t : anns[i].targets) {
      if (unit(rng) < 0.2) continue;  // missed target
      PredictedTarget pt;
      const double x1 = t.box[0] + jitter(rng), y1 = t.box[1] + jitter(rng);
      // Jittered, but never with a negative side (the readers refuse those).
      pt.detection.box = {x1, y1, std::max(x1, t.box[2] + jitter(rng)),
                          std::max(y1, t.box[3] + jitter(rng))};
      // Quantised scores give ties within and across samples.
      pt.detection.score = std::round(unit(rng) * 20) / 20;
      p.targets.push_back(pt);
    }
    const int fps = (i == 7) ? 120 : static_cast<int>(rng() % 3);  // one sample over maxDets
    for (int k = 0; k < fps; ++k) {
      PredictedTarget pt;
      const auto b = RandomBox(rng);
      pt.detection.box = {b[0], b[1], b[2], b[3]};
      pt.detection.score = unit(rng);
      p.targets.push_back(pt);
    }
    if (unit(rng) < 0.8) {
      std::vector<data::RleMask> masks;
      for (const PredictedTarget& t : p.targets) {
        const Box& b = t.detection.box;
        masks.push_back(BoxMask({static_cast<float>(std::clamp(b[0], 0.0, double(kW))),
                                 static_cast<float>(std::clamp(b[1], 0.0, double(kH))),
                                 static_cast<float>(std::clamp(b[2], 0.0, double(kW))),
                                 static_cast<float>(std::clamp(b[3], 0.0, double(kH)))}));
      }
      p.mask = masks.empty() ? BoxMask({0, 0, 0, 0}) : data::Union(masks);
    }
    out.push_back(p);
  }
  out.push_back({"not_in_split", {}, {}});
  return out;
}

void ExpectNumber(const Json& got, const Json& want, const std::string& where) {
  if (want.is_null()) {
    EXPECT_TRUE(got.is_null()) << where << ": got " << got.dump();
    return;
  }
  ASSERT_TRUE(got.is_number()) << where << ": got " << got.dump() << ", want " << want.dump();
  EXPECT_NEAR(got.get<double>(), want.get<double>(), 1e-9) << where;
}

void ExpectGroup(const Json& cpp, const Json& py, const std::string& where) {
  for (const char* k : {"samples", "ground_truth", "detections"}) {
    EXPECT_EQ(cpp[k], py[k]) << where << "." << k;
  }
  for (const char* k : {"ap50", "ap50_95", "ap75", "ar50_95", "miou", "iou_background",
                        "iou_foreground", "mean_sample_iou"}) {
    ExpectNumber(cpp[k], py[k], where + "." + k);
  }
  for (const char* k : {"ap_per_iou", "recall_per_iou"}) {
    ASSERT_EQ(cpp[k].size(), py[k].size()) << where << "." << k;
    for (size_t t = 0; t < py[k].size(); ++t) {
      ExpectNumber(cpp[k][t], py[k][t], where + "." + k + "[" + std::to_string(t) + "]");
    }
  }
  EXPECT_EQ(cpp["confusion"], py["confusion"]) << where;
  // docs/client.md: the C++ groups have the Python reference's keys (it adds nothing else).
  for (const auto& [k, v] : cpp.items()) EXPECT_TRUE(py.contains(k)) << where << "." << k;
}

TEST(PythonParity, SameFiguresOnTheSamePredictionsFile) {
  const char* src = std::getenv("POTAMOI_SOURCE_DIR");
  if (src == nullptr || !fs::exists(fs::path(src) / "tools/reference/potamoi_ref/metrics.py")) {
    GTEST_SKIP() << "tools/reference/potamoi_ref/metrics.py not found (POTAMOI_SOURCE_DIR unset?)";
  }
  const fs::path dir = fs::temp_directory_path() / ("potamoi_parity_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  std::mt19937 rng(20240613);
  const std::vector<data::Annotation> anns = WriteDataset(dir / "ds", 90, rng);
  const std::vector<Prediction> preds = RandomPredictions(anns, rng);
  ASSERT_TRUE(WritePredictions(dir / "preds.jsonl", preds).ok());

  // C++: the same path as `eval --from-predictions`.
  auto reader = data::DatasetReader::Open(dir / "ds");
  ASSERT_TRUE(reader.ok()) << reader.status();
  std::vector<data::Annotation> split_anns;
  for (const std::string& id : reader->ids(data::Split::kVal)) {
    split_anns.push_back(*reader->ReadAnnotation(id));
  }
  auto read_back = ReadPredictions(dir / "preds.jsonl");
  ASSERT_TRUE(read_back.ok()) << read_back.status();
  auto report = Evaluate(split_anns, *read_back);
  ASSERT_TRUE(report.ok()) << report.status();
  const Json cpp = ReportToJson(*report);

  const std::string cmd =
      std::string("cd '") + src +
      "' && PYTHONPATH=tools/reference /usr/bin/python3 -c '"
      "import sys; from potamoi_ref import metrics as M; "
      "r, _ = M.score_predictions(sys.argv[1], sys.argv[2], \"val\"); print(M.to_json(r))' '" +
      (dir / "preds.jsonl").string() + "' '" + (dir / "ds").string() + "' > '" +
      (dir / "py.json").string() + "' 2> '" + (dir / "py.err").string() + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::ifstream err(dir / "py.err");
    std::stringstream ss;
    ss << err.rdbuf();
    FAIL() << "python failed (" << rc << "): " << ss.str();
  }
  std::ifstream in(dir / "py.json");
  const Json py = Json::parse(in);

  ExpectGroup(cpp["overall"], py["overall"], "overall");
  for (const char* key : {"sentence_pattern", "query_type", "waterway"}) {
    ASSERT_EQ(cpp[key].size(), py[key].size()) << key;
    for (auto it = py[key].begin(); it != py[key].end(); ++it) {
      ASSERT_TRUE(cpp[key].contains(it.key())) << key << "." << it.key();
      ExpectGroup(cpp[key][it.key()], it.value(), std::string(key) + "." + it.key());
    }
  }
  EXPECT_EQ(cpp["missing_predictions"], py["missing_predictions"]);
  EXPECT_EQ(cpp["extra_predictions"], py["extra_predictions"]);
  // The data must exercise the interesting paths.
  EXPECT_GT(cpp["missing_predictions"].get<int>(), 0);
  EXPECT_GT(cpp["overall"]["ap50"].get<double>(), cpp["overall"]["ap50_95"].get<double>());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace potamoi::client::eval
