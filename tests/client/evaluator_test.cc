// Evaluate(): grouping, missing predictions, and the predictions JSON-lines round trip.
#include "client/eval/evaluator.h"

#include <cstdio>
#include <filesystem>
#include <vector>

#include "client/eval/predictions.h"
#include "data/file_io.h"
#include "gtest/gtest.h"

namespace potamoi::client::eval {
namespace {

constexpr double kTol = 1e-12;

data::RleMask BoxMask(int h, int w, int x1, int y1, int x2, int y2) {
  std::vector<uint8_t> px(static_cast<size_t>(h) * w, 0);
  for (int y = y1; y < y2; ++y) {
    for (int x = x1; x < x2; ++x) px[static_cast<size_t>(y) * w + x] = 1;
  }
  return data::EncodeMask(px.data(), h, w);
}

data::Annotation Sample(std::string id, data::SentencePattern sp, data::QueryType qt,
                        std::vector<data::BoxXyxy> boxes) {
  data::Annotation a;
  a.id = id;
  a.frame = id;
  a.sentence_pattern = sp;
  a.query_type = qt;
  a.image_height = 20;
  a.image_width = 40;
  std::vector<data::RleMask> masks;
  for (const auto& b : boxes) {
    data::Target t;
    t.box = b;
    t.mask = BoxMask(20, 40, b[0], b[1], b[2], b[3]);
    masks.push_back(t.mask);
    a.targets.push_back(t);
  }
  a.mask = masks.empty() ? BoxMask(20, 40, 0, 0, 0, 0) : data::Union(masks);
  return a;
}

Prediction Perfect(const data::Annotation& a) {
  Prediction p;
  p.id = a.id;
  double score = 0.9;
  for (const data::Target& t : a.targets) {
    p.targets.push_back({{{t.box[0], t.box[1], t.box[2], t.box[3]}, score}, 0, 0, 0});
    score -= 0.1;
  }
  p.mask = a.mask;
  return p;
}

TEST(Evaluate, PerfectAndMissingPredictionsPerGroup) {
  using SP = data::SentencePattern;
  using QT = data::QueryType;
  std::vector<data::Annotation> anns = {
      Sample("a", SP::kQuestion, QT::kNumber, {{0, 0, 10, 10}, {20, 5, 30, 15}}),
      Sample("b", SP::kQuestion, QT::kCategory, {{5, 5, 15, 15}}),
      Sample("c", SP::kExclamation, QT::kCategory, {{1, 1, 9, 9}}),
  };
  // "a" and "b" perfect, "c" missing, plus an unknown id.
  std::vector<Prediction> preds = {Perfect(anns[0]), Perfect(anns[1])};
  preds.push_back({"zzz", {}, {}});
  absl::StatusOr<EvalReport> r = Evaluate(anns, preds);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->missing_predictions, 1);
  EXPECT_EQ(r->extra_predictions, 1);
  EXPECT_EQ(r->overall.num_samples, 3);
  // Overall: 3 of 4 targets found with perfect precision -> AP = mean over thresholds of
  // precision 1 up to recall 0.75 (76 of 101 thresholds).
  EXPECT_NEAR(r->overall.boxes.ap, 76.0 / 101, kTol);
  EXPECT_NEAR(r->overall.boxes.ar, 0.75, kTol);

  ASSERT_EQ(r->by_sentence_pattern.size(), 2u);
  EXPECT_EQ(r->by_sentence_pattern[0].name, "question");  // enum order: question < exclamation
  EXPECT_NEAR(r->by_sentence_pattern[0].boxes.ap, 1, kTol);
  EXPECT_NEAR(r->by_sentence_pattern[0].miou(), 1, kTol);
  EXPECT_EQ(r->by_sentence_pattern[1].name, "exclamation");
  EXPECT_NEAR(r->by_sentence_pattern[1].boxes.ap, 0, kTol);
  // 64 foreground pixels missed out of 800: fg IoU 0, bg IoU 736/800.
  EXPECT_NEAR(r->by_sentence_pattern[1].miou(), (0 + 736.0 / 800) / 2, kTol);

  ASSERT_EQ(r->by_query_type.size(), 2u);
  EXPECT_EQ(r->by_query_type[0].name, "number");
  EXPECT_EQ(r->by_query_type[1].name, "category");
  EXPECT_EQ(r->by_query_type[1].num_samples, 2);
  EXPECT_NEAR(r->by_query_type[1].boxes.ap50, 51.0 / 101, kTol);

  nlohmann::ordered_json j = ReportToJson(*r);
  EXPECT_NEAR(j["overall"]["ap50_95"].get<double>(), 76.0 / 101, kTol);
  EXPECT_EQ(j["sentence_pattern"]["question"]["samples"], 2);
  const std::string text = FormatReportText(*r);
  EXPECT_NE(text.find("| question"), std::string::npos) << text;
  EXPECT_NE(text.find("75.25"), std::string::npos) << text;  // 76/101 in percent
}

// The per-sample foreground IoU weighs every prompt alike, unlike the pooled mIoU; a
// prompt with nothing to find counts 1 when nothing is predicted and 0 otherwise.
TEST(Evaluate, MeanSampleIouAveragesPromptsAlike) {
  using SP = data::SentencePattern;
  using QT = data::QueryType;
  std::vector<data::Annotation> anns = {
      Sample("big", SP::kQuestion, QT::kCategory, {{0, 0, 20, 20}}),    // 400 px
      Sample("small", SP::kQuestion, QT::kCategory, {{30, 0, 32, 2}}),  // 4 px
      Sample("none", SP::kQuestion, QT::kCategory, {}),
      Sample("none-hit", SP::kQuestion, QT::kCategory, {}),
  };
  std::vector<Prediction> preds;
  for (const data::Annotation& a : anns) preds.push_back(Perfect(a));
  preds[1].mask = BoxMask(20, 40, 30, 0, 32, 1);  // half of the small target: IoU 0.5
  preds[3].mask = BoxMask(20, 40, 0, 0, 1, 1);    // a pixel where there is nothing: IoU 0
  absl::StatusOr<EvalReport> r = Evaluate(anns, preds);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NEAR(r->overall.mean_sample_iou, (1 + 0.5 + 1 + 0) / 4, kTol);
  EXPECT_NEAR(r->overall.masks.ForegroundIou(), 402.0 / 405, kTol);  // pooled: 402 / (402 + 1 + 2)
  EXPECT_NEAR(ReportToJson(*r)["overall"]["mean_sample_iou"].get<double>(), 0.625, kTol);
  EXPECT_NE(FormatReportText(*r).find("IoU/sample"), std::string::npos);
}

// Targets with scene objects are scored on the best box (score >= 0.25, IoU >= 0.5) that
// carried radar; a box below the score, one that does not overlap, or one without radar
// points counts as found (or not) but gives no range.
TEST(Evaluate, RadarAnswersAgainstTheSceneObjects) {
  using SP = data::SentencePattern;
  using QT = data::QueryType;
  std::vector<data::Annotation> anns = {
      Sample("a", SP::kQuestion, QT::kNumber, {{0, 0, 10, 10}, {20, 5, 30, 15}}),
      Sample("b", SP::kQuestion, QT::kCategory, {{5, 5, 15, 15}, {30, 0, 40, 10}}),
      Sample("c", SP::kQuestion, QT::kCategory, {{1, 1, 9, 9}})};
  const auto add_objects = [](data::Annotation* a, std::vector<std::array<float, 2>> truth) {
    for (size_t i = 0; i < truth.size(); ++i) {
      a->targets[i].instance = static_cast<int>(i);
      data::SceneObject o;
      o.instance = static_cast<int>(i);
      o.distance_m = truth[i][0];
      o.radial_velocity_mps = truth[i][1];
      a->objects.push_back(o);
    }
  };
  add_objects(&anns[0], {{{50, -2}}, {{10, 0}}});
  add_objects(&anns[1], {{{30, 1}}, {{80, 0}}});
  // "c" has no objects (real WaterVG): not counted.
  std::vector<Prediction> preds(2);
  preds[0].id = "a";
  preds[0].targets = {{{{0, 0, 10, 10}, 0.9}, 53, -1.5, 4},   // |err| 3 m, 0.5 m/s
                      {{{0, 0, 10, 10}, 0.95}, 55, -2, 0},    // better score, no radar
                      {{{20, 5, 30, 15}, 0.2}, 10, 0, 3},     // below 0.25: not found
                      {{{0.5, 0, 10, 10}, 0.5}, 99, 99, 9}};  // matches, lower score
  preds[1].id = "b";
  preds[1].targets = {{{{5, 5, 15, 15}, 0.8}, 30.5, 2, 2},  // 0.5 m, 1 m/s
                      {{{30, 0, 34, 10}, 0.9}, 80, 0, 5}};  // IoU 0.4: not found
  absl::StatusOr<EvalReport> r = Evaluate(anns, preds);
  ASSERT_TRUE(r.ok()) << r.status();
  const RadarAccuracy& radar = r->radar;
  EXPECT_EQ(radar.targets, 4);
  EXPECT_EQ(radar.found, 2);
  // The 0.95 box (no radar) is a's best match for target 0: found without a range.
  EXPECT_EQ(radar.with_range, 1);
  EXPECT_NEAR(radar.range_median_abs_error_m, 0.5, kTol);
  EXPECT_NEAR(radar.range_within_10pct, 1, kTol);
  EXPECT_NEAR(radar.velocity_median_abs_error_mps, 1, kTol);
  EXPECT_NEAR(radar.velocity_within_0_5mps, 0, kTol);

  // Without the radar-less box, a's target 0 takes the 0.9 box: errors 3 and 0.5 m.
  preds[0].targets.erase(preds[0].targets.begin() + 1);
  r = Evaluate(anns, preds);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->radar.with_range, 2);
  EXPECT_NEAR(r->radar.range_median_abs_error_m, 1.75, kTol);
  EXPECT_NEAR(r->radar.range_mean_abs_error_m, 1.75, kTol);
  EXPECT_NEAR(r->radar.range_within_2m, 0.5, kTol);
  EXPECT_NEAR(r->radar.range_within_10pct, 1, kTol);  // 3 <= 5 (10 % of 50 m)
  EXPECT_NEAR(r->radar.velocity_within_0_5mps, 0.5, kTol);
  const nlohmann::ordered_json j = ReportToJson(*r);
  EXPECT_EQ(j["radar"]["with_range"], 2);
  EXPECT_NEAR(j["radar"]["range_median_abs_error_m"].get<double>(), 1.75, kTol);
  EXPECT_NE(FormatReportText(*r).find("| radar"), std::string::npos);

  // A lower cut (a model's own serving threshold) takes a's 0.2 box for target 1: exact.
  r = Evaluate(anns, preds, DefaultCocoParams(), 0.15);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->radar.found, 3);
  EXPECT_EQ(r->radar.with_range, 3);
  EXPECT_NEAR(r->radar.range_median_abs_error_m, 0.5, kTol);  // errors 3, 0, 0.5 m
  EXPECT_NEAR(ReportToJson(*r)["radar"]["min_score"].get<double>(), 0.15, kTol);
  EXPECT_NE(FormatReportText(*r).find("score >= 0.150"), std::string::npos);

  // Nothing with a range: the error statistics are undefined, not 0.
  r = Evaluate(anns, {});
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->radar.targets, 4);
  EXPECT_EQ(r->radar.found, 0);
  EXPECT_TRUE(ReportToJson(*r)["radar"]["range_median_abs_error_m"].is_null());
}

TEST(Evaluate, WrongMaskSizeNamesTheSample) {
  std::vector<data::Annotation> anns = {
      Sample("s1", data::SentencePattern::kQuestion, data::QueryType::kNumber, {{0, 0, 2, 2}})};
  Prediction p = Perfect(anns[0]);
  p.mask = BoxMask(10, 10, 0, 0, 2, 2);
  absl::StatusOr<EvalReport> r = Evaluate(anns, {p});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("s1"), std::string::npos);
}

TEST(Predictions, RoundTripThroughJsonLines) {
  Prediction p;
  p.id = "000042_1";
  p.targets.push_back({{{1.5, 2.25, 30.125, 40}, 0.912345678}, 12.5, -1.25, 3});
  p.targets.push_back({{{0, 0, 1, 1}, 0.1f}, 0, 0, 0});
  p.mask = BoxMask(20, 40, 1, 2, 30, 18);
  Prediction empty;
  empty.id = "x";
  const auto path = std::filesystem::temp_directory_path() / "potamoi_predictions_test.jsonl";
  ASSERT_TRUE(WritePredictions(path, {p, empty}).ok());
  absl::StatusOr<std::vector<Prediction>> back = ReadPredictions(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), 2u);
  const Prediction& q = (*back)[0];
  EXPECT_EQ(q.id, p.id);
  ASSERT_EQ(q.targets.size(), 2u);
  EXPECT_EQ(q.targets[0].detection.box, p.targets[0].detection.box);
  EXPECT_EQ(q.targets[0].detection.score, p.targets[0].detection.score);
  EXPECT_EQ(q.targets[1].detection.score, p.targets[1].detection.score);  // exact double
  EXPECT_EQ(q.targets[0].range_m, 12.5);
  EXPECT_EQ(q.targets[0].radar_point_count, 3);
  EXPECT_EQ(q.mask, p.mask);
  EXPECT_TRUE((*back)[1].mask.empty());
  EXPECT_TRUE((*back)[1].targets.empty());
}

// A directory opens as a stream that reads as empty: every sample would have scored as
// unpredicted, and the command succeeded. Missing files and bad lines name the path.
TEST(Predictions, ADirectoryOrMissingFileIsAnErrorNotAnEmptyFile) {
  const auto dir = std::filesystem::temp_directory_path() / "potamoi_predictions_dir_test";
  std::filesystem::create_directories(dir);
  absl::StatusOr<std::vector<Prediction>> r = ReadPredictions(dir);
  std::filesystem::remove(dir);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
  r = ReadPredictions(dir / "absent.jsonl");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound) << r.status();
  const auto path = std::filesystem::temp_directory_path() / "potamoi_predictions_bad_test.jsonl";
  ASSERT_TRUE(data::WriteFileAtomically(path, "\n{\"id\": \"a\", \"targets\": []}\r\n{").ok());
  r = ReadPredictions(path);
  std::filesystem::remove(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("potamoi_predictions_bad_test.jsonl:3: "), std::string::npos)
      << r.status();
}

TEST(Predictions, MalformedLinesAreRejectedWithTheField) {
  EXPECT_EQ(ParsePrediction("{").status().code(), absl::StatusCode::kInvalidArgument);
  absl::StatusOr<Prediction> p = ParsePrediction(R"({"id": "a", "targets": [{"box": [1, 2]}]})");
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("targets[0].box"), std::string::npos) << p.status();
  p = ParsePrediction(R"({"id": "a", "targets": [{"box": [1, 2, 3, 4]}]})");
  EXPECT_NE(p.status().message().find("score"), std::string::npos) << p.status();
  p = ParsePrediction(R"({"targets": []})");
  EXPECT_NE(p.status().message().find("id"), std::string::npos) << p.status();
  // A box with a negative side (x2 < x1, y2 < y1): COCO's evaluator would ignore it where
  // this one counted a false positive; refused instead. A flat box is still a box.
  for (const char* bad : {"[5, 2, 3, 4]", "[1, 9, 3, 4]", "[1, 2, 1e400, 4]"}) {
    p = ParsePrediction(
        absl::StrCat(R"({"id": "a", "targets": [{"box": )", bad, R"(, "score": 0.5}]})"));
    EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
  EXPECT_TRUE(
      ParsePrediction(R"({"id": "a", "targets": [{"box": [1, 2, 1, 4], "score": 0.5}]})").ok());
}

TEST(Predictions, RadarFieldsAreCheckedWhenPresent) {
  const std::string box = R"({"id": "a", "targets": [{"box": [1, 2, 3, 4], "score": 0.5, )";
  // An integral count written as a float (Python's json of a numpy value) keeps the range.
  absl::StatusOr<Prediction> p =
      ParsePrediction(box + R"("range_m": 31.5, "radar_point_count": 3.0}]})");
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->targets[0].radar_point_count, 3);
  EXPECT_EQ(p->targets[0].range_m, 31.5);
  p = ParsePrediction(box + R"("range_m": null, "radar_point_count": 0}]})");
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->targets[0].radar_point_count, 0);
  for (const char* bad : {R"("range_m": "31.5"})", R"("radial_velocity_mps": [1]})",
                          R"("radar_point_count": 2.5})", R"("radar_point_count": -1})",
                          R"("radar_point_count": "3"})", R"("radar_point_count": 1e12})"}) {
    p = ParsePrediction(box + bad + "]}");
    ASSERT_FALSE(p.ok()) << bad;
    EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(p.status().message().find("targets[0]."), std::string::npos) << p.status();
  }
}

}  // namespace
}  // namespace potamoi::client::eval
