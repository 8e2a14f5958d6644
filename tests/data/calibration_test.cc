#include "data/calibration.h"

#include <filesystem>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/data/temp_dir.h"

namespace potamoi::data {
namespace {

using ::testing::HasSubstr;

// Radar 0.5 m below and 0.1 m right of the camera: camera = radar + (0.1, 0.5, 0), no rotation.
constexpr std::array<double, 16> kShift = {1, 0, 0, 0.1, 0, 1, 0, 0.5, 0, 0, 1, 0, 0, 0, 0, 1};

TEST(Calibration, ProjectsByHandArithmetic) {
  const Calibration c = MakeCalibration(1000, 800, 960, 540, kShift);
  double u = 0, v = 0, depth = 0;
  // p = (1.9, -0.5, 20) -> camera (2, 0, 20) -> u = 1000*2/20 + 960 = 1060, v = 0 + 540.
  ASSERT_TRUE(c.Project(1.9, -0.5, 20, &u, &v, &depth));
  EXPECT_DOUBLE_EQ(u, 1060);
  EXPECT_DOUBLE_EQ(v, 540);
  EXPECT_DOUBLE_EQ(depth, 20);
  // p = (-0.1, 1.5, 10) -> camera (0, 2, 10) -> u = 960, v = 800*2/10 + 540 = 700.
  ASSERT_TRUE(c.Project(-0.1, 1.5, 10, &u, &v, nullptr));
  EXPECT_DOUBLE_EQ(u, 960);
  EXPECT_DOUBLE_EQ(v, 700);
}

TEST(Calibration, RotatedExtrinsic) {
  // Camera x = radar z, camera z = -radar x (a 90-degree yaw), camera y = radar y.
  const std::array<double, 16> t = {0, 0, 1, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 0, 1};
  const Calibration c = MakeCalibration(500, 500, 100, 50, t);
  double u, v, depth;
  // p = (-4, 1, 2) -> camera (2, 1, 4): u = 500*2/4 + 100 = 350, v = 500/4 + 50 = 175.
  ASSERT_TRUE(c.Project(-4, 1, 2, &u, &v, &depth));
  EXPECT_DOUBLE_EQ(u, 350);
  EXPECT_DOUBLE_EQ(v, 175);
  EXPECT_DOUBLE_EQ(depth, 4);
}

TEST(Calibration, RejectsPointsBehindCamera) {
  const Calibration c = MakeCalibration(1000, 1000, 960, 540, kShift);
  double u = -7, v = -7, depth = 0;
  EXPECT_FALSE(c.Project(0, 0, -5, &u, &v, &depth));
  EXPECT_DOUBLE_EQ(depth, -5);
  EXPECT_EQ(u, -7);  // untouched
  EXPECT_FALSE(c.Project(0, 0, 0, nullptr, nullptr, nullptr));
}

TEST(Calibration, ProjectToPixelRoundsHalfToEvenAndClips) {
  const Calibration c = MakeCalibration(1, 1, 0, 0, Calibration{}.t_camera_radar);
  int u = -1, v = -1;
  ASSERT_TRUE(ProjectToPixel(c, 2.5, 3.5, 1, 10, 10, &u, &v));
  EXPECT_EQ(u, 2);
  EXPECT_EQ(v, 4);
  EXPECT_FALSE(ProjectToPixel(c, 9.6, 0, 1, 10, 10, &u, &v));  // rounds to 10 = width
  EXPECT_FALSE(ProjectToPixel(c, -0.6, 0, 1, 10, 10, &u, &v));
  EXPECT_TRUE(ProjectToPixel(c, -0.4, 0, 1, 10, 10, &u, &v));
  EXPECT_EQ(u, 0);
  EXPECT_FALSE(ProjectToPixel(c, 1, 1, -1, 10, 10, &u, &v));
}

TEST(Calibration, IntrinsicAccessors) {
  const Calibration c = MakeCalibration(1000, 800, 960, 540, kShift);
  EXPECT_EQ(CameraMatrix(c), (std::array<double, 9>{1000, 0, 960, 0, 800, 540, 0, 0, 1}));
  const Intrinsics k = GetIntrinsics(c);
  EXPECT_EQ(k.fx, 1000);
  EXPECT_EQ(k.fy, 800);
  EXPECT_EQ(k.cx, 960);
  EXPECT_EQ(k.cy, 540);
}

// A projection [K | p] (a KITTI-style offset) becomes K with the offset folded into the
// extrinsic, the form the service takes: both project every point alike.
TEST(Calibration, ProjectionOffsetFoldsIntoTheExtrinsic) {
  Calibration c = MakeCalibration(1000, 800, 960, 540, kShift);
  EXPECT_EQ(RadarToCameraForCameraMatrix(c), c.t_camera_radar) << "[K | 0]: unchanged";
  const double b[3] = {0.5, -0.2, 0.1};  // p = K * b
  c.projection[3] = 1000 * b[0] + 960 * b[2];
  c.projection[7] = 800 * b[1] + 540 * b[2];
  c.projection[11] = b[2];
  const Calibration folded = MakeCalibration(1000, 800, 960, 540, RadarToCameraForCameraMatrix(c));
  for (const auto& [x, y, z] : {std::array<double, 3>{0, 0, 5}, {3, -1, 20}, {-7, 2, 60.5}}) {
    double u1, v1, d1, u2, v2, d2;
    ASSERT_TRUE(c.Project(x, y, z, &u1, &v1, &d1));
    ASSERT_TRUE(folded.Project(x, y, z, &u2, &v2, &d2));
    EXPECT_NEAR(u1, u2, 1e-9);
    EXPECT_NEAR(v1, v2, 1e-9);
    EXPECT_NEAR(d1, d2, 1e-12);
  }
}

TEST(Calibration, FormatIsWaterScenesLayout) {
  const Calibration c = MakeCalibration(1000, 800, 960.5, 540, kShift);
  EXPECT_EQ(FormatCalibration(c),
            "t_camera_radar: 1 0 0 0.1 0 1 0 0.5 0 0 1 0 0 0 0 1\n"
            "camera_projection: 1000 0 960.5 0 0 800 540 0 0 0 1 0\n");
}

TEST(Calibration, ParseRoundTripsExactly) {
  Calibration c = MakeCalibration(1234.5678901234567, 1e-7, 0.1 + 0.2, -3, kShift);
  c.t_camera_radar[3] = 1.0 / 3.0;
  absl::StatusOr<Calibration> back = ParseCalibration(FormatCalibration(c));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, c);
}

TEST(Calibration, ParseAcceptsAnyNameCrlfAndBlankLines) {
  const std::string text =
      "\nT_cam_radar 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\r\n"
      "\n   P2:\t2 0 3 0 0 2 4 0 0 0 1 0\r\n\n";
  absl::StatusOr<Calibration> c = ParseCalibration(text);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(GetIntrinsics(*c).cy, 4);
  // Unnamed lines are data too.
  c = ParseCalibration("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n2 0 3 0 0 2 4 0 0 0 1 0\n");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(GetIntrinsics(*c).fx, 2);
}

TEST(Calibration, ParseErrorsNameTheLine) {
  struct Case {
    std::string text, message;
  };
  const std::vector<Case> cases = {
      {"a: 1 0 0\nb: 2 0 3 0 0 2 4 0 0 0 1 0\n",
       "f.txt:1: t_camera_radar (4x4): expected 16 numbers, got 3"},
      {"a: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n\nb: 2 0 3 0 0 2 4 0 0 0 1\n",
       "f.txt:3: camera_projection (3x4): expected 12 numbers, got 11"},
      {"a: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\nb: 2 0 3 0 0 2 x 0 0 0 1 0\n",
       "f.txt:2: camera_projection (3x4): value 6 'x' is not a number"},
      {"a: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n", "f.txt: expected 2 lines"},
      {"a: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\nb: 2 0 3 0 0 2 4 0 0 0 1 0\nc: 1\n",
       "f.txt:3: unexpected third"},
  };
  for (const Case& c : cases) {
    absl::StatusOr<Calibration> r = ParseCalibration(c.text, "f.txt");
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << c.text;
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(c.message)) << c.text;
  }
}

TEST(Calibration, FileRoundTripAndNotFound) {
  const testing::TempDir tmp;
  const std::filesystem::path& dir = tmp.path();
  const Calibration c = MakeCalibration(1000, 800, 960, 540, kShift);
  ASSERT_TRUE(WriteCalibrationFile(dir / "a.txt", c).ok());
  absl::StatusOr<Calibration> back = ReadCalibrationFile(dir / "a.txt");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, c);
  EXPECT_EQ(ReadCalibrationFile(dir / "missing.txt").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace potamoi::data
