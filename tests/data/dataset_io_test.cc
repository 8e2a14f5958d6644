#include "data/dataset_io.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "data/annotation_json.h"
#include "data/calibration.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/core.hpp"
#include "opencv2/imgcodecs.hpp"
#include "tests/data/sample_fixtures.h"
#include "tests/data/temp_dir.h"

namespace potamoi::data {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void Spew(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out << bytes;
}

// Smooth 8x6 BGR gradient (JPEG keeps it close).
cv::Mat TestImage() {
  cv::Mat img(6, 8, CV_8UC3);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(20 * x, 30 * y, 128);
    }
  }
  return img;
}

std::vector<RadarPoint> TestRadar() {
  RadarPoint p;
  p.timestamp = 1682000000.5;
  p.range = 21.3f;
  p.x = 1.5f;
  p.z = 21.2f;
  p.u = 3;
  p.v = 2;
  p.label = 4;
  p.instance = 3;
  return {p, RadarPoint{}};
}

Calibration TestCalib() {
  return MakeCalibration(10, 10, 4, 3, {1, 0, 0, 0.1, 0, 1, 0, 0.2, 0, 0, 1, 0, 0, 0, 0, 1});
}

DatasetInfo TestInfo() {
  DatasetInfo info;
  info.generator = "data_test";
  info.seed = 7;
  info.image_width = 8;
  info.image_height = 6;
  return info;
}

// Writes two frames and three samples (train, val, train) into `root`.
void WriteSmallDataset(const fs::path& root) {
  absl::StatusOr<DatasetWriter> w = DatasetWriter::Create(root, TestInfo());
  ASSERT_TRUE(w.ok()) << w.status();
  ASSERT_TRUE(w->WriteFrame("f2", TestImage(), 90, TestRadar(), TestCalib()).ok());
  ASSERT_TRUE(w->WriteFrame("f1", TestImage(), 90, {}, TestCalib()).ok());
  Annotation a = testing::MakeAnnotation("s_b", "f2");
  a.split = Split::kTrain;
  ASSERT_TRUE(w->WriteSample(a).ok());
  ASSERT_TRUE(w->WriteSample(testing::MakeAnnotation("s_c", "f1")).ok());  // val
  a.id = "s_a";
  a.frame = "f1";
  ASSERT_TRUE(w->WriteSample(a).ok());
  absl::Status s = w->Finish();
  ASSERT_TRUE(s.ok()) << s;
}

TEST(DatasetIo, WriteThenReadRoundTrips) {
  const testing::TempDir tmp;
  WriteSmallDataset(tmp.path());

  absl::StatusOr<DatasetReader> r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok()) << r.status();
  DatasetInfo expected_info = TestInfo();
  expected_info.num_samples = 3;
  EXPECT_EQ(r->info(), expected_info);
  EXPECT_THAT(r->ids(Split::kTrain), ElementsAre("s_a", "s_b"));
  EXPECT_THAT(r->ids(Split::kVal), ElementsAre("s_c"));
  EXPECT_TRUE(r->ids(Split::kTest).empty());

  absl::StatusOr<Annotation> a = r->ReadAnnotation("s_b");
  ASSERT_TRUE(a.ok()) << a.status();
  Annotation expected = testing::MakeAnnotation("s_b", "f2");
  expected.split = Split::kTrain;
  EXPECT_EQ(*a, expected);

  absl::StatusOr<std::vector<RadarPoint>> radar = r->ReadRadar("f2");
  ASSERT_TRUE(radar.ok()) << radar.status();
  EXPECT_EQ(*radar, TestRadar());
  absl::StatusOr<Calibration> calib = r->ReadCalibration("f2");
  ASSERT_TRUE(calib.ok()) << calib.status();
  EXPECT_EQ(*calib, TestCalib());

  absl::StatusOr<cv::Mat> image = r->ReadImage("f2");
  ASSERT_TRUE(image.ok()) << image.status();
  ASSERT_EQ(image->type(), CV_8UC3);
  ASSERT_EQ(image->rows, 6);
  ASSERT_EQ(image->cols, 8);
  EXPECT_LT(cv::norm(*image, TestImage(), cv::NORM_INF), 40);  // lossy, but close

  absl::StatusOr<std::string> bytes = r->ReadImageBytes("f2");
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(*bytes, Slurp(tmp.path() / "image" / "f2.jpg"));
  EXPECT_EQ(bytes->substr(0, 2), "\xff\xd8");  // JPEG SOI
}

// WaterScenes names its frames by their timestamps: such ids are written and read back
// with every file of the frame (the reader refused them).
TEST(DatasetIo, TimestampFrameIdsRoundTrip) {
  const testing::TempDir tmp;
  const std::string frame = "1664246698.44130";
  {
    absl::StatusOr<DatasetWriter> w = DatasetWriter::Create(tmp.path(), TestInfo());
    ASSERT_TRUE(w.ok()) << w.status();
    ASSERT_TRUE(w->WriteFrame(frame, TestImage(), 90, TestRadar(), TestCalib()).ok());
    Annotation a = testing::MakeAnnotation(frame + "_0", frame);
    a.split = Split::kTrain;
    ASSERT_TRUE(w->WriteSample(a).ok());
    ASSERT_TRUE(w->Finish().ok());
  }
  absl::StatusOr<DatasetReader> r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_THAT(r->ids(Split::kTrain), ElementsAre(frame + "_0"));
  absl::StatusOr<Annotation> a = r->ReadAnnotation(frame + "_0");
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->frame, frame);
  absl::StatusOr<std::vector<RadarPoint>> radar = r->ReadRadar(frame);
  ASSERT_TRUE(radar.ok()) << radar.status();
  EXPECT_EQ(*radar, TestRadar());
  EXPECT_TRUE(r->ReadCalibration(frame).ok());
  EXPECT_TRUE(r->ReadImage(frame).ok());
}

TEST(DatasetIo, ReadSampleLoadsRequestedParts) {
  const testing::TempDir tmp;
  WriteSmallDataset(tmp.path());
  absl::StatusOr<DatasetReader> r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok()) << r.status();

  absl::StatusOr<Sample> s = r->ReadSample("s_b");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->annotation.frame, "f2");
  EXPECT_FALSE(s->image.empty());
  EXPECT_TRUE(s->image_bytes.empty());
  EXPECT_EQ(s->radar, TestRadar());
  EXPECT_EQ(s->calibration, TestCalib());

  SampleParts parts;
  parts.image = false;
  parts.image_bytes = true;
  parts.radar = false;
  parts.calibration = false;
  s = r->ReadSample("s_a", parts);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->image.empty());
  EXPECT_FALSE(s->image_bytes.empty());
  EXPECT_TRUE(s->radar.empty());
}

TEST(DatasetIo, WritingIsByteDeterministic) {
  const testing::TempDir tmp;
  WriteSmallDataset(tmp.path() / "a");
  WriteSmallDataset(tmp.path() / "b");
  std::map<std::string, std::string> files_a, files_b;
  for (const auto& e : fs::recursive_directory_iterator(tmp.path() / "a")) {
    if (e.is_regular_file()) {
      files_a[fs::relative(e.path(), tmp.path() / "a").string()] = Slurp(e.path());
    }
  }
  for (const auto& e : fs::recursive_directory_iterator(tmp.path() / "b")) {
    if (e.is_regular_file()) {
      files_b[fs::relative(e.path(), tmp.path() / "b").string()] = Slurp(e.path());
    }
  }
  // dataset.json, 3 splits, 2 x (image, radar, calib), 3 annotations.
  EXPECT_EQ(files_a.size(), 13u);
  ASSERT_EQ(files_a.size(), files_b.size());
  for (const auto& [name, bytes] : files_a) {
    EXPECT_TRUE(files_b.count(name) && files_b[name] == bytes) << name;
  }
  EXPECT_EQ(files_a["splits/train.txt"], "s_a\ns_b\n");
  EXPECT_EQ(files_a["splits/test.txt"], "");
  EXPECT_EQ(files_a["dataset.json"],
            "{\n  \"format\": \"watervg-1\",\n  \"generator\": \"data_test\",\n  \"seed\": 7,\n"
            "  \"image_width\": 8,\n  \"image_height\": 6,\n  \"num_samples\": 3\n}\n");
}

TEST(DatasetIo, WriterRejectsBadInput) {
  const testing::TempDir tmp;
  absl::StatusOr<DatasetWriter> w = DatasetWriter::Create(tmp.path(), TestInfo());
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_EQ(w->WriteFrame("a/b", TestImage(), 90, {}, {}).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(w->WriteFrame("f", cv::Mat(), 90, {}, {}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(w->WriteFrame("f", cv::Mat(6, 8, CV_8UC1), 90, {}, {}).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(w->WriteFrame("f", TestImage(), 0, {}, {}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(w->WriteFrameJpeg("f", "not a jpeg", {}, {}).code(),
            absl::StatusCode::kInvalidArgument);
  ASSERT_TRUE(w->WriteFrame("f", TestImage(), 90, {}, {}).ok());
  EXPECT_EQ(w->WriteFrame("f", TestImage(), 90, {}, {}).code(), absl::StatusCode::kAlreadyExists);

  Annotation a = testing::MakeAnnotation("s1", "f");
  ASSERT_TRUE(w->WriteSample(a).ok());
  EXPECT_EQ(w->WriteSample(a).code(), absl::StatusCode::kAlreadyExists);
  Annotation bad = testing::MakeAnnotation("s2", "f");
  bad.mask = EmptyMask(6, 8);
  absl::Status s = w->WriteSample(bad);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("sample 's2': mask: is not the union"));

  Annotation orphan = testing::MakeAnnotation("s3", "never_written");
  ASSERT_TRUE(w->WriteSample(orphan).ok());
  s = w->Finish();
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(s.message()), HasSubstr("frame 'never_written' was not written"));
}

TEST(DatasetIo, WriterChecksImageSizeAndFinishOnce) {
  const testing::TempDir tmp;
  absl::StatusOr<DatasetWriter> w = DatasetWriter::Create(tmp.path(), TestInfo());
  ASSERT_TRUE(w.ok()) << w.status();
  ASSERT_TRUE(w->WriteFrame("f", cv::Mat(10, 10, CV_8UC3, cv::Scalar(1, 2, 3)), 90, {}, {}).ok());
  EXPECT_EQ(w->WriteSample(testing::MakeAnnotation("s", "f")).code(),
            absl::StatusCode::kInvalidArgument);
  ASSERT_TRUE(w->Finish().ok());
  EXPECT_EQ(w->Finish().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(w->WriteFrame("g", TestImage(), 90, {}, {}).code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST(DatasetIo, WriteFrameJpegKeepsBytes) {
  const testing::TempDir tmp;
  WriteSmallDataset(tmp.path() / "src");
  const std::string jpeg = Slurp(tmp.path() / "src" / "image" / "f1.jpg");
  absl::StatusOr<DatasetWriter> w = DatasetWriter::Create(tmp.path() / "dst", TestInfo());
  ASSERT_TRUE(w.ok()) << w.status();
  ASSERT_TRUE(w->WriteFrameJpeg("g", jpeg, {}, TestCalib()).ok());
  ASSERT_TRUE(w->WriteSample(testing::MakeAnnotation("s", "g")).ok());
  ASSERT_TRUE(w->Finish().ok());
  EXPECT_EQ(Slurp(tmp.path() / "dst" / "image" / "g.jpg"), jpeg);
}

TEST(DatasetIo, ReaderRejectsBadDatasets) {
  const testing::TempDir tmp;
  EXPECT_EQ(DatasetReader::Open(tmp.path() / "nothing").status().code(),
            absl::StatusCode::kNotFound);

  Spew(tmp.path() / "dataset.json", R"({"format": "watervg-2"})");
  absl::StatusOr<DatasetReader> r = DatasetReader::Open(tmp.path());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()),
              HasSubstr("format: expected 'watervg-1', got 'watervg-2'"));
  Spew(tmp.path() / "dataset.json", R"({"generator": "x"})");
  EXPECT_THAT(std::string(DatasetReader::Open(tmp.path()).status().message()),
              HasSubstr("format: missing"));
  Spew(tmp.path() / "dataset.json", "{not json");
  EXPECT_EQ(DatasetReader::Open(tmp.path()).status().code(), absl::StatusCode::kInvalidArgument);

  // Only `format` is required; missing split files read as empty splits.
  Spew(tmp.path() / "dataset.json", R"({"format": "watervg-1"})");
  r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->ids(Split::kTrain).empty());

  fs::create_directories(tmp.path() / "splits");
  Spew(tmp.path() / "splits" / "val.txt", "ok_1\n../etc\n");
  r = DatasetReader::Open(tmp.path());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("val.txt:2: id '../etc'"));
}

TEST(DatasetIo, ReaderErrorsForMissingOrInconsistentFiles) {
  const testing::TempDir tmp;
  WriteSmallDataset(tmp.path());
  absl::StatusOr<DatasetReader> r = DatasetReader::Open(tmp.path());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->ReadAnnotation("nope").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(r->ReadAnnotation("../dataset").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(r->ReadImage("nope").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(r->ReadRadar("nope").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(r->ReadCalibration("nope").status().code(), absl::StatusCode::kNotFound);

  // An annotation stored under another id's name.
  fs::copy_file(tmp.path() / "annotations" / "s_a.json", tmp.path() / "annotations" / "s_x.json");
  absl::StatusOr<Annotation> a = r->ReadAnnotation("s_x");
  EXPECT_EQ(a.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(a.status().message()), HasSubstr("id: expected 's_x'"));

  // An image whose size disagrees with the annotation.
  std::vector<uchar> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", cv::Mat(10, 10, CV_8UC3, cv::Scalar(0, 0, 0)), jpeg));
  Spew(tmp.path() / "image" / "f1.jpg", std::string(jpeg.begin(), jpeg.end()));
  absl::StatusOr<Sample> sample = r->ReadSample("s_a");
  EXPECT_EQ(sample.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(sample.status().message()), HasSubstr("has image_size [6, 8]"));

  // A corrupt image and a corrupt radar file name the file.
  Spew(tmp.path() / "image" / "f1.jpg", "garbage");
  EXPECT_THAT(std::string(r->ReadImage("f1").status().message()), HasSubstr("f1.jpg"));
  Spew(tmp.path() / "radar" / "f1.csv", "range,doppler\n1,2\n");
  absl::StatusOr<std::vector<RadarPoint>> radar = r->ReadRadar("f1");
  EXPECT_EQ(radar.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(radar.status().message()), HasSubstr("f1.csv:1: header lacks"));
}

}  // namespace
}  // namespace potamoi::data
