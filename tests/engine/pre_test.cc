// engine/pre against the reference's preprocess.py (fixtures written at test time), plus
// the error paths of image decoding and calibration.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "engine/pre/image_decode.h"
#include "engine/pre/image_tensor.h"
#include "engine/pre/preprocess_config.h"
#include "engine/pre/rvp_map.h"
#include "gtest/gtest.h"
#include "opencv2/imgcodecs.hpp"
#include "tests/engine/api_test_util.h"

namespace potamoi::engine::pre {
namespace {

using ::potamoi::engine::testing::Fixtures;
using ::potamoi::engine::testing::ReadFile;
using ::potamoi::engine::testing::SourceDir;

PreprocessConfig ConfigNamed(const std::string& name) {
  const auto j =
      nlohmann::json::parse(ReadFile(SourceDir() + "/tools/reference/configs/" + name + ".json"));
  auto c = PreprocessConfigFromJson(j);
  EXPECT_TRUE(c.ok()) << c.status();
  return *c;
}

// Means and stds are applied as floats: one that rounds to 0 or inf there would make
// every input NaN and every answer silently empty, so loading refuses it.
TEST(PreprocessConfig, RefusesNormalisationOutsideFloatsSafeRange) {
  nlohmann::json j =
      nlohmann::json::parse(ReadFile(SourceDir() + "/tools/reference/configs/tiny.json"));
  ASSERT_TRUE(PreprocessConfigFromJson(j).ok());
  for (const auto& [key, value] : std::vector<std::pair<std::string, double>>{
           {"image_std", 1e-50}, {"image_std", 0}, {"image_mean", 1e300}, {"image_mean", -2e6}}) {
    nlohmann::json bad = j;
    bad[key][1] = value;
    const auto c = PreprocessConfigFromJson(bad);
    EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument) << key << " " << value;
    EXPECT_NE(c.status().message().find(key + "[1]"), std::string::npos) << c.status();
  }
  nlohmann::json standardize = j;
  standardize["rvp_norm"] = {{"mode", "nonempty_standardize"}, {"std", {1, 1e-40, 1}}};
  EXPECT_FALSE(PreprocessConfigFromJson(standardize).ok());
}

std::span<const uint8_t> Bytes(const std::string& s) {
  return {reinterpret_cast<const uint8_t*>(s.data()), s.size()};
}

// The radar map tests' setting: a 64 x 64 input, and a pinhole camera K (f, cx, cy) at the
// radar's own frame (identity extrinsic).
PreprocessConfig Input64() {
  PreprocessConfig config;
  config.input_h = config.input_w = 64;
  return config;
}
Calibration PinholeAtRadar(double f, double cx, double cy) {
  Calibration c;
  c.intrinsics = {f, 0, cx, 0, f, cy, 0, 0, 1};
  c.radar_to_camera = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  return c;
}

class PreFixture : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { fx_ = new Fixtures(); }
  static void TearDownTestSuite() { delete fx_; }
  void SetUp() override { ASSERT_TRUE(fx_->ok()) << "tools/reference/fixtures.py failed"; }
  static inline Fixtures* fx_ = nullptr;
};

TEST_F(PreFixture, ImageTensorIsBitIdentical) {
  const PreprocessConfig config = ConfigNamed("tiny");
  const ImageNormalizer norm(config);
  const auto ref = fx_->inputs.Values<float>("input.image");
  const int64_t plane = int64_t{config.input_h} * config.input_w;
  for (int b = 0; b < 2; ++b) {
    const std::string png = ReadFile(fx_->path("image" + std::to_string(b) + ".png"));
    cv::Mat rgb, scratch;
    ASSERT_TRUE(DecodeImage({PixelFormat::kEncoded, Bytes(png)}, 1 << 24, &rgb).ok());
    const ResizeGeometry g = ComputeGeometry(config, rgb.cols, rgb.rows);
    std::vector<float> out(3 * plane);
    norm.Run(rgb, g, &scratch, out.data());
    int64_t diff = 0;
    for (int64_t i = 0; i < 3 * plane; ++i) diff += out[i] != ref[b * 3 * plane + i];
    EXPECT_EQ(diff, 0) << "sample " << b;

    // The raw RGB path gives the same tensor.
    const auto raw = fx_->inputs.Values<uint8_t>("image" + std::to_string(b) + ".rgb");
    const auto shape = fx_->inputs.Get("image" + std::to_string(b) + ".rgb").shape;
    cv::Mat rgb2;
    ASSERT_TRUE(DecodeImage({PixelFormat::kRgb8,
                             {raw.data(), raw.size()},
                             static_cast<int>(shape[1]),
                             static_cast<int>(shape[0])},
                            1 << 24, &rgb2)
                    .ok());
    std::vector<float> out2(3 * plane);
    norm.Run(rgb2, g, &scratch, out2.data());
    EXPECT_EQ(out2, out) << "sample " << b;
  }
}

// A frame over twice the input both ways takes the box-averaging shrink first; the tensor
// stays bit-identical to the reference's.
TEST_F(PreFixture, LargeImageIsShrunkLikeTheReference) {
  const PreprocessConfig config = ConfigNamed("tiny");
  const ImageNormalizer norm(config);
  const auto ref = fx_->inputs.Values<float>("input.image_large");
  const std::string png = ReadFile(fx_->path("image_large.png"));
  cv::Mat rgb, scratch;
  ASSERT_TRUE(DecodeImage({PixelFormat::kEncoded, Bytes(png)}, 1 << 24, &rgb).ok());
  const ResizeGeometry g = ComputeGeometry(config, rgb.cols, rgb.rows);
  ASSERT_EQ(ShrinkFactor(rgb.cols, rgb.rows, g.content_w, g.content_h), 2);
  std::vector<float> out(3 * int64_t{config.input_h} * config.input_w);
  ASSERT_EQ(ref.size(), out.size());
  norm.Run(rgb, g, &scratch, out.data());
  int64_t diff = 0;
  for (size_t i = 0; i < out.size(); ++i) diff += out[i] != ref[i];
  EXPECT_EQ(diff, 0);
}

TEST(Resize, ShrinkFactorIsTheLargestWholeFactorKeepingTheContentSize) {
  EXPECT_EQ(ShrinkFactor(640, 360, 448, 256), 1);    // the training frames: no shrink
  EXPECT_EQ(ShrinkFactor(1280, 720, 448, 256), 2);   // then bilinear from 640 x 360
  EXPECT_EQ(ShrinkFactor(1920, 1080, 448, 256), 4);  // 480 x 270
  EXPECT_EQ(ShrinkFactor(1920, 300, 448, 256), 1);   // the smaller ratio decides
  EXPECT_EQ(ShrinkFactor(100, 50, 448, 256), 1);     // upscaling
}

TEST_F(PreFixture, RvpMapIsBitIdentical) {
  const PreprocessConfig config = ConfigNamed("tiny");
  const RvpBuilder builder(config);
  const auto ref = fx_->inputs.Values<float>("input.rvp");
  const int64_t plane = int64_t{config.input_h} * config.input_w;
  for (int b = 0; b < 2; ++b) {
    const std::string key = "radar" + std::to_string(b);
    const auto pts = fx_->inputs.Values<float>(key + ".points");
    const auto t = fx_->inputs.Values<double>(key + ".t_camera_radar");
    const auto p = fx_->inputs.Values<double>(key + ".projection");
    auto calib = MakeCalibration(p, t);
    ASSERT_TRUE(calib.ok()) << calib.status();
    std::vector<RadarPoint> points;
    for (size_t i = 0; i + 5 <= pts.size(); i += 5) {
      points.push_back({pts[i], pts[i + 1], pts[i + 2], pts[i + 3], pts[i + 4], -1});
    }
    const auto hw = fx_->index["decode"][b]["orig_hw"];
    const ResizeGeometry g = ComputeGeometry(config, hw[1].get<int>(), hw[0].get<int>());
    std::vector<float> out(3 * plane);
    RvpResult result;
    builder.Build(points, *calib, g, out.data(), &result);
    int64_t diff = 0, filled = 0;
    for (int64_t i = 0; i < 3 * plane; ++i) {
      diff += out[i] != ref[b * 3 * plane + i];
      filled += ref[b * 3 * plane + i] != 0;
    }
    EXPECT_EQ(diff, 0) << "sample " << b;
    EXPECT_GT(filled, 10) << "sample " << b;
    EXPECT_EQ(static_cast<int>(result.projected.size()) + result.points_dropped,
              static_cast<int>(points.size()));
    EXPECT_GT(result.points_dropped, 0) << "the fixture has points outside the image";
  }
}

TEST(Rvp, DropsAndCountsNonFiniteAndAbsurdPoints) {
  const PreprocessConfig config = Input64();
  const Calibration c = PinholeAtRadar(50, 32, 32);
  ASSERT_TRUE(ValidateCalibration(c).ok());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<RadarPoint> pts = {
      {0, 0, 10, 1, 2, -1},   {nan, 0, 10, 1, 2, -1},  {0, inf, 10, 1, 2, -1},
      {0, 0, 10, nan, 2, -1}, {0, 0, 10, 1, inf, -1},  {0, 0, 10, 1, 2, nan},
      {0, 0, -5, 1, 2, -1},   {100, 0, 1, 1, 2, -1},   {0, 0, 10, 1e38f, 2, -1},
      {0, 0, 2e6f, 1, 2, -1}, {0, 0, 10, 1, -1e7f, -1}};
  std::vector<float> out(3 * 64 * 64);
  RvpResult r;
  RvpBuilder(config).Build(pts, c, ComputeGeometry(config, 64, 64), out.data(), &r);
  EXPECT_EQ(r.projected.size(), 1u);
  EXPECT_EQ(r.points_dropped, 10);
  EXPECT_FLOAT_EQ(out[32 * 64 + 32], 10.0f);  // range channel at the principal point
  EXPECT_FLOAT_EQ(out[64 * 64 + 32 * 64 + 32], 1.0f);
  EXPECT_FLOAT_EQ(out[2 * 64 * 64 + 32 * 64 + 32], 2.0f);
}

// A point just inside the right edge whose column, a double, rounds up to the width as a
// float: kept inside the frame, where Run's check wants it (it refused the whole batch).
TEST(Rvp, APointJustInsideTheEdgeStaysInside) {
  const PreprocessConfig config = Input64();
  const Calibration c = PinholeAtRadar(1000, 960, 540);
  const float x = std::nextafter(9.6f, 0.0f);  // u = 1919.99994..., 1920.0f as a float
  ASSERT_LT(100.0 * x + 960, 1920.0);
  ASSERT_EQ(static_cast<float>(100.0 * x + 960), 1920.0f);
  std::vector<RadarPoint> pts = {{x, 0, 10, 1, 2, -1}};
  std::vector<float> out(3 * 64 * 64);
  RvpResult r;
  RvpBuilder(config).Build(pts, c, ComputeGeometry(config, 1920, 1080), out.data(), &r);
  ASSERT_EQ(r.projected.size(), 1u);
  EXPECT_LT(r.projected[0].u, 1920.0f);
  EXPECT_GT(r.projected[0].u, 1919.99f);
}

TEST(Rvp, SmallestRangeWinsAndStandardises) {
  PreprocessConfig config = Input64();
  config.rvp_standardize = true;
  config.rvp_mean = {10, 0, 0};
  config.rvp_std = {2, 1, 1};
  const Calibration c = PinholeAtRadar(50, 32, 32);
  std::vector<RadarPoint> pts = {{0, 0, 20, 5, 1, -1}, {0, 0, 12, 7, 1, -1}, {0, 0, 30, 9, 1, 12}};
  std::vector<float> out(3 * 64 * 64);
  RvpResult r;
  RvpBuilder(config).Build(pts, c, ComputeGeometry(config, 64, 64), out.data(), &r);
  EXPECT_FLOAT_EQ(out[32 * 64 + 32], 1.0f);            // (12 - 10) / 2
  EXPECT_FLOAT_EQ(out[64 * 64 + 32 * 64 + 32], 7.0f);  // the first of the two 12 m points
  EXPECT_FLOAT_EQ(out[0], 0.0f);                       // empty pixels stay 0
}

TEST(Calibration, RejectsBadShapesAndValues) {
  const std::vector<double> k9 = {50, 0, 32, 0, 50, 32, 0, 0, 1};
  const std::vector<double> t16 = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  EXPECT_TRUE(MakeCalibration(k9, t16).ok());
  const std::vector<double> p12 = {50, 0, 32, 0, 0, 50, 32, 0, 0, 0, 1, 0};
  EXPECT_TRUE(MakeCalibration(p12, t16).ok());
  EXPECT_EQ(MakeCalibration(std::vector<double>(8, 1), t16).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeCalibration(k9, std::vector<double>(12, 0)).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto bad = k9;
  bad[4] = std::nan("");
  EXPECT_EQ(MakeCalibration(bad, t16).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MakeCalibration(std::vector<double>(9, 0), t16).status().code(),
            absl::StatusCode::kInvalidArgument);  // singular K
  auto bad_t = t16;
  bad_t[15] = 0;
  EXPECT_EQ(MakeCalibration(k9, bad_t).status().code(), absl::StatusCode::kInvalidArgument);
  bad_t = t16;
  bad_t[3] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(MakeCalibration(k9, bad_t).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ImageDecode, RejectsBadInput) {
  cv::Mat out;
  const auto code = [&](const ImageView& v, int64_t cap = 1 << 24) {
    return DecodeImage(v, cap, &out).code();
  };
  EXPECT_EQ(code({PixelFormat::kEncoded, {}}), absl::StatusCode::kInvalidArgument);
  const std::string junk = "definitely not an image";
  EXPECT_EQ(code({PixelFormat::kEncoded, Bytes(junk)}), absl::StatusCode::kInvalidArgument);
  // A valid PNG, then truncated and with a corrupted body.
  cv::Mat img(20, 30, CV_8UC3, cv::Scalar(10, 20, 30));
  std::vector<uint8_t> png, jpg;
  cv::imencode(".png", img, png);
  cv::imencode(".jpg", img, jpg);
  EXPECT_EQ(code({PixelFormat::kEncoded, png}), absl::StatusCode::kOk);
  EXPECT_EQ(out.cols, 30);
  EXPECT_EQ(code({PixelFormat::kEncoded, jpg}), absl::StatusCode::kOk);
  EXPECT_EQ(code({PixelFormat::kEncoded, {png.data(), 20}}), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code({PixelFormat::kEncoded, {png.data(), png.size() / 2}}),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code({PixelFormat::kEncoded, {jpg.data(), 4}}), absl::StatusCode::kInvalidArgument);
  auto broken = jpg;
  for (size_t i = broken.size() / 3; i < broken.size(); ++i) broken[i] = 0;
  // libjpeg would return grey rows for the lost data; the engine refuses it
  // (jpeg_decode_test.cc).
  EXPECT_EQ(code({PixelFormat::kEncoded, broken}), absl::StatusCode::kInvalidArgument);
  // Oversized: the cap is checked from the header, before decoding.
  EXPECT_EQ(code({PixelFormat::kEncoded, png}, 599), absl::StatusCode::kInvalidArgument);
  auto huge = png;  // IHDR claims 100000 x 100000
  huge[16] = 0;
  huge[17] = 0x01;
  huge[18] = 0x86;
  huge[19] = 0xA0;
  huge[20] = 0;
  huge[21] = 0x01;
  huge[22] = 0x86;
  huge[23] = 0xA0;
  EXPECT_EQ(code({PixelFormat::kEncoded, huge}), absl::StatusCode::kInvalidArgument);
  auto zero = png;  // IHDR claims 0 x 20
  zero[16] = zero[17] = zero[18] = zero[19] = 0;
  EXPECT_EQ(code({PixelFormat::kEncoded, zero}), absl::StatusCode::kInvalidArgument);
  // Raw buffers.
  std::vector<uint8_t> raw(4 * 5 * 3, 7);
  EXPECT_EQ(code({PixelFormat::kRgb8, raw, 5, 4}), absl::StatusCode::kOk);
  EXPECT_EQ(code({PixelFormat::kBgr8, raw, 5, 4}), absl::StatusCode::kOk);
  EXPECT_EQ(code({PixelFormat::kRgb8, raw, 6, 4}), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code({PixelFormat::kRgb8, raw, 0, 4}), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code({PixelFormat::kRgb8, raw, -5, -4}), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code({PixelFormat::kRgb8, raw, 5, 4}, 19), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(code({PixelFormat::kRgb8, {}, 100000, 100000}), absl::StatusCode::kInvalidArgument);
}

TEST(ImageDecode, BgrIsSwappedToRgb) {
  std::vector<uint8_t> bgr = {1, 2, 3};
  cv::Mat out;
  ASSERT_TRUE(DecodeImage({PixelFormat::kBgr8, bgr, 1, 1}, 10, &out).ok());
  EXPECT_EQ(out.at<cv::Vec3b>(0, 0), cv::Vec3b(3, 2, 1));
}

// `jpeg` with an EXIF APP1 segment right after SOI whose only tag is Orientation.
std::string WithExifOrientation(const std::vector<uchar>& jpeg, uint16_t orientation) {
  std::string tiff = "II*";  // little-endian TIFF header
  const auto put = [&tiff](uint32_t value, int bytes) {
    for (int b = 0; b < bytes; ++b) tiff.push_back(static_cast<char>((value >> (8 * b)) & 0xff));
  };
  tiff.push_back('\0');
  put(8, 4);            // the IFD follows the header
  put(1, 2);            // one entry:
  put(0x0112, 2);       //   Orientation,
  put(3, 2);            //   SHORT,
  put(1, 4);            //   one value,
  put(orientation, 4);  //   stored in place
  put(0, 4);            // no next IFD
  const size_t length = 2 + 6 + tiff.size();
  std::string out(jpeg.begin(), jpeg.begin() + 2);
  out += {'\xff', '\xe1', static_cast<char>(length >> 8), static_cast<char>(length & 0xff)};
  out.append("Exif\0\0", 6);
  out += tiff;
  out.append(jpeg.begin() + 2, jpeg.end());
  return out;
}

// The calibration is in the stored pixel grid, so a rotation tag must not turn the frame.
TEST(ImageDecode, IgnoresExifOrientation) {
  cv::Mat img(20, 40, CV_8UC3, cv::Scalar(0, 0, 0));
  img(cv::Rect(0, 0, 10, 20)).setTo(cv::Scalar(255, 255, 255));
  std::vector<uchar> jpg;
  ASSERT_TRUE(cv::imencode(".jpg", img, jpg));
  const std::string tagged = WithExifOrientation(jpg, 6);  // "rotate 90° clockwise"
  ASSERT_EQ(cv::imdecode(std::vector<uchar>(tagged.begin(), tagged.end()), cv::IMREAD_COLOR).cols,
            20)
      << "OpenCV should honour the tag by default, or this test proves nothing";
  cv::Mat plain, decoded;
  ASSERT_TRUE(DecodeImage({PixelFormat::kEncoded, {jpg.data(), jpg.size()}}, 1 << 20, &plain).ok());
  ASSERT_TRUE(DecodeImage({PixelFormat::kEncoded, Bytes(tagged)}, 1 << 20, &decoded).ok());
  EXPECT_EQ(decoded.cols, 40);
  EXPECT_EQ(decoded.rows, 20);
  EXPECT_EQ(cv::norm(plain, decoded, cv::NORM_INF), 0);
}

TEST(Geometry, LetterboxMatchesReferenceRounding) {
  PreprocessConfig c;
  c.input_h = c.input_w = 640;
  c.resize = ResizeMode::kLetterbox;
  const ResizeGeometry g = ComputeGeometry(c, 1920, 1080);
  EXPECT_EQ(g.content_w, 640);
  EXPECT_EQ(g.content_h, 360);
  EXPECT_EQ(g.pad_x, 0);
  EXPECT_EQ(g.pad_y, 140);
  EXPECT_DOUBLE_EQ(g.scale_x, 1.0 / 3);
}

TEST(Geometry, LetterboxImageIsPaddedGrey) {
  PreprocessConfig c;
  c.input_h = c.input_w = 64;
  c.resize = ResizeMode::kLetterbox;
  cv::Mat rgb(32, 64, CV_8UC3, cv::Scalar(255, 255, 255)), scratch;
  const ImageNormalizer norm(c);
  std::vector<float> out(3 * 64 * 64);
  norm.Run(rgb, ComputeGeometry(c, 64, 32), &scratch, out.data());
  EXPECT_EQ(out[0], norm.Value(0, kLetterboxFill));
  EXPECT_EQ(out[32 * 64], norm.Value(0, 255));
  EXPECT_EQ(out[63 * 64 + 63], norm.Value(0, kLetterboxFill));
}

}  // namespace
}  // namespace potamoi::engine::pre
