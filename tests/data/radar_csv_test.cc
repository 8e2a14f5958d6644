#include "data/radar_csv.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/data/temp_dir.h"

namespace potamoi::data {
namespace {

using ::testing::HasSubstr;

constexpr char kHeader[] =
    "timestamp,range,doppler,azimuth,elevation,power,x,y,z,comp_height,comp_velocity,u,v,label,"
    "instance\n";

RadarPoint SomePoint() {
  RadarPoint p;
  p.timestamp = 1682000000.123456;
  p.range = 20.5f;
  p.doppler = -1.25f;
  p.azimuth = 5.710593f;
  p.elevation = 0.1f;
  p.power = 13.0f;
  p.x = 2.0f;
  p.y = -0.5f;
  p.z = 20.4f;
  p.comp_height = 0.7f;
  p.comp_velocity = -3.0f;
  p.u = 1060;
  p.v = 540;
  p.label = 4;
  p.instance = 2;
  return p;
}

TEST(RadarCsv, FormatsHeaderAndShortestNumbers) {
  EXPECT_EQ(FormatRadarCsv({}), kHeader);
  EXPECT_EQ(FormatRadarCsv({SomePoint(), RadarPoint{}}),
            std::string(kHeader) +
                "1682000000.123456,20.5,-1.25,5.710593,0.1,13,2,-0.5,20.4,0.7,-3,1060,540,4,2\n"
                "0,0,0,0,0,0,0,0,0,0,0,-1,-1,-1,-1\n");
}

TEST(RadarCsv, RandomPointsRoundTripExactly) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> f(-1000.f, 1000.f);
  std::uniform_real_distribution<double> t(1.6e9, 1.7e9);
  std::vector<RadarPoint> points(500);
  for (RadarPoint& p : points) {
    p.timestamp = t(rng);
    p.range = f(rng);
    p.doppler = f(rng) * 1e-3f;
    p.azimuth = f(rng);
    p.elevation = f(rng) * 1e-6f;
    p.power = f(rng);
    p.x = f(rng);
    p.y = std::numeric_limits<float>::denorm_min();
    p.z = std::numeric_limits<float>::max();
    p.comp_height = -0.0f;
    p.comp_velocity = f(rng);
    p.u = std::round(f(rng));
    p.v = -1;
    p.label = static_cast<int>(rng() % 9) - 1;
    p.instance = static_cast<int>(rng() % 100);
  }
  absl::StatusOr<std::vector<RadarPoint>> back = ParseRadarCsv(FormatRadarCsv(points));
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), points.size());
  for (size_t i = 0; i < points.size(); ++i) EXPECT_EQ((*back)[i], points[i]) << "point " << i;
}

TEST(RadarCsv, ReadsColumnsByNameWithRcsAliasAndDefaults) {
  const std::string text =
      "z,x,y,rcs,extra,elevation,azimuth,doppler,range\r\n"
      " 10 , 1,2,3.5,hello,0,0,-1,10.2\r\n"
      "\n";
  absl::StatusOr<std::vector<RadarPoint>> r = ParseRadarCsv(text, "f.csv");
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->size(), 1u);
  const RadarPoint& p = (*r)[0];
  EXPECT_EQ(p.z, 10);
  EXPECT_EQ(p.x, 1);
  EXPECT_EQ(p.y, 2);
  EXPECT_EQ(p.power, 3.5f);
  EXPECT_EQ(p.doppler, -1);
  EXPECT_EQ(p.range, 10.2f);
  EXPECT_EQ(p.timestamp, 0);
  EXPECT_EQ(p.u, -1);
  EXPECT_EQ(p.label, -1);
  EXPECT_EQ(p.instance, -1);
}

// A file with both: "power" is read, whichever comes first (as the reference reads it).
TEST(RadarCsv, PowerWinsOverRcsInEitherOrder) {
  for (const char* header : {"range,doppler,azimuth,elevation,rcs,x,y,z,power\n",
                             "range,doppler,azimuth,elevation,power,x,y,z,rcs\n"}) {
    const bool rcs_first =
        std::string_view(header).find("rcs") < std::string_view(header).find("power");
    const std::string row = rcs_first ? "4,0,0,0,5,1,2,3,30\n" : "4,0,0,0,30,1,2,3,5\n";
    absl::StatusOr<std::vector<RadarPoint>> r = ParseRadarCsv(header + row, "both.csv");
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_EQ(r->size(), 1u);
    EXPECT_EQ((*r)[0].power, 30) << header;
  }
}

TEST(RadarCsv, SkipsAUtf8ByteOrderMark) {
  absl::StatusOr<std::vector<RadarPoint>> r = ParseRadarCsv(
      "\xEF\xBB\xBFrange,doppler,azimuth,elevation,power,x,y,z\n4,0,0,0,1,1,2,3\n", "excel.csv");
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->size(), 1u);
  EXPECT_EQ((*r)[0].x, 1);
  EXPECT_EQ((*r)[0].range, 4);
}

TEST(RadarCsv, AcceptsIntegerValuedFloatLabels) {
  const std::string text =
      "range,doppler,azimuth,elevation,power,x,y,z,label,instance\n"
      "1,2,3,4,5,6,7,8,3.0,-1.0\n";
  absl::StatusOr<std::vector<RadarPoint>> r = ParseRadarCsv(text);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ((*r)[0].label, 3);
  EXPECT_EQ((*r)[0].instance, -1);
}

TEST(RadarCsv, MalformedFilesNameFileLineAndColumn) {
  const std::string good_row = "0,1,2,3,4,5,6,7,8,9,10,11,12,1,1\n";
  struct Case {
    std::string text, message;
  };
  const std::vector<Case> cases = {
      {"timestamp,range,azimuth,elevation,power,x,y,z\n1,2,3,4,5,6,7,8\n",
       "radar/a.csv:1: header lacks required column 'doppler'"},
      {"range,doppler,azimuth,elevation,x,y,z\n",
       "header lacks required column 'power' (or 'rcs')"},
      {std::string(kHeader) + good_row + "0,1,abc,3,4,5,6,7,8,9,10,11,12,1,1\n",
       "radar/a.csv:3: column 'doppler': 'abc' is not a finite number"},
      {std::string(kHeader) + "0,1,2,3,4,5,6,7,8,9,10,11,12,1\n",
       "radar/a.csv:2: expected 15 fields (as the header), got 14"},
      {std::string(kHeader) + "0,1,2,3,4,5,6,7,8,9,10,11,12,1,1,1\n", "got 16"},
      {std::string(kHeader) + "0,1,2,3,4,5,6,7,8,9,10,11,12,1.5,1\n",
       "radar/a.csv:2: column 'label': '1.5' is not an integer"},
      {std::string(kHeader) + "0,1,2,3,4,nan,6,7,8,9,10,11,12,1,1\n", "column 'power': 'nan'"},
      {std::string(kHeader) + "0,1,2,3,4,5,,7,8,9,10,11,12,1,1\n", "column 'x': ''"},
      {std::string(kHeader) + "0,1,2,3,4,5,6,7,1e99,9,10,11,12,1,1\n", "column 'z': '1e99'"},
      {"", "radar/a.csv: empty file"},
  };
  for (const Case& c : cases) {
    absl::StatusOr<std::vector<RadarPoint>> r = ParseRadarCsv(c.text, "radar/a.csv");
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << c.text;
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(c.message)) << c.text;
  }
}

TEST(RadarCsv, FileRoundTripAndNotFound) {
  const testing::TempDir tmp;
  const std::vector<RadarPoint> points = {SomePoint(), RadarPoint{}};
  ASSERT_TRUE(WriteRadarCsv(tmp.path() / "r.csv", points).ok());
  absl::StatusOr<std::vector<RadarPoint>> back = ReadRadarCsv(tmp.path() / "r.csv");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, points);
  absl::StatusOr<std::vector<RadarPoint>> missing = ReadRadarCsv(tmp.path() / "no.csv");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace potamoi::data
