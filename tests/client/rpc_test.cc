// Request building, response conversion, backoff and connection option checks (no server).
#include <cmath>
#include <limits>
#include <string>

#include "client/rpc/connection.h"
#include "client/rpc/inputs.h"
#include "client/rpc/response.h"
#include "data/calibration.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace potamoi::client::rpc {
namespace {

TEST(BackoffDelay, ExponentialCappedAndJittered) {
  RetryOptions o;
  o.initial_backoff_ms = 50;
  o.multiplier = 2;
  o.max_backoff_ms = 300;
  o.jitter = 0.2;
  EXPECT_EQ(BackoffDelay(o, 1, 0.5).count(), 50);
  EXPECT_EQ(BackoffDelay(o, 2, 0.5).count(), 100);
  EXPECT_EQ(BackoffDelay(o, 3, 0.5).count(), 200);
  EXPECT_EQ(BackoffDelay(o, 4, 0.5).count(), 300);  // capped
  EXPECT_EQ(BackoffDelay(o, 9, 0.5).count(), 300);
  EXPECT_EQ(BackoffDelay(o, 1, 0.0).count(), 40);       // -20 %
  EXPECT_EQ(BackoffDelay(o, 1, 0.999999).count(), 60);  // +20 %
}

TEST(ConnectionCreate, RejectsInconsistentTlsOptions) {
  ConnectionOptions o;
  o.ca_path = "/nonexistent/ca.pem";
  EXPECT_EQ(Connection::Create(o).status().code(), absl::StatusCode::kInvalidArgument);
  o.tls = true;
  EXPECT_EQ(Connection::Create(o).status().code(), absl::StatusCode::kNotFound);
  o.ca_path.clear();
  o.cert_path = "/tmp/cert.pem";
  EXPECT_EQ(Connection::Create(o).status().code(), absl::StatusCode::kInvalidArgument);
  o.targets.clear();
  EXPECT_FALSE(Connection::Create(o).ok());
}

TEST(ConnectionCreate, RoundRobinOverTargets) {
  ConnectionOptions o;
  o.targets = {"127.0.0.1:1", "127.0.0.1:2", "127.0.0.1:3"};
  absl::StatusOr<std::unique_ptr<Connection>> c = Connection::Create(o);
  ASSERT_TRUE(c.ok()) << c.status();
  size_t seen[4];
  for (size_t& i : seen) (*c)->NextStub(&i);
  EXPECT_EQ(seen[0], 0u);
  EXPECT_EQ(seen[1], 1u);
  EXPECT_EQ(seen[2], 2u);
  EXPECT_EQ(seen[3], 0u);
}

TEST(ConnectionGround, RetriesUnavailableThenGivesUp) {
  ConnectionOptions o;
  o.targets = {"127.0.0.1:1"};  // nothing listens on port 1
  o.retry.max_attempts = 3;
  o.retry.initial_backoff_ms = 1;
  o.retry.max_backoff_ms = 2;
  o.deadline_ms = 5000;
  auto c = Connection::Create(o);
  ASSERT_TRUE(c.ok()) << c.status();
  v1::GroundResponse resp;
  int attempts = 0;
  grpc::Status s = (*c)->Ground(v1::GroundRequest(), &resp, &attempts);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  EXPECT_EQ(attempts, 3);
}

TEST(FillRadar, SixFloatsPerPointWithRange) {
  data::RadarPoint p;
  p.x = 1;
  p.y = 2;
  p.z = 3;
  p.comp_velocity = -0.5f;
  p.doppler = 9;  // not sent: the service wants the compensated velocity
  p.power = 20;
  p.range = 3.7f;
  v1::RadarPoints out;
  FillRadar({p, p}, &out);
  EXPECT_TRUE(out.has_range());
  ASSERT_EQ(out.packed_size(), 12);
  EXPECT_EQ(out.packed(3), -0.5f);
  EXPECT_EQ(out.packed(4), 20);
  EXPECT_EQ(out.packed(5), 3.7f);
  FillRadar({}, &out);
  EXPECT_EQ(out.packed_size(), 0);
  EXPECT_FALSE(out.has_range());
}

TEST(FillCalibration, IntrinsicsAndExtrinsic) {
  std::array<double, 16> t{1, 0, 0, 0.5, 0, 1, 0, -0.2, 0, 0, 1, 0.1, 0, 0, 0, 1};
  data::Calibration c = data::MakeCalibration(800, 810, 320, 180, t);
  v1::Calibration out;
  FillCalibration(c, &out);
  ASSERT_EQ(out.intrinsics_size(), 9);
  EXPECT_EQ(out.intrinsics(0), 800);
  EXPECT_EQ(out.intrinsics(2), 320);
  EXPECT_EQ(out.intrinsics(4), 810);
  EXPECT_EQ(out.intrinsics(5), 180);
  EXPECT_EQ(out.intrinsics(8), 1);
  ASSERT_EQ(out.radar_to_camera_size(), 16);
  EXPECT_EQ(out.radar_to_camera(3), 0.5);
  EXPECT_EQ(out.radar_to_camera(7), -0.2);
}

TEST(MaskFromProto, DecodesAndValidates) {
  std::vector<uint8_t> px = {0, 1, 1, 0, 1, 0};
  data::RleMask m = data::EncodeMask(px.data(), 2, 3);
  v1::RleMask p;
  p.set_height(2);
  p.set_width(3);
  p.set_counts(data::CompressCounts(m.counts));
  absl::StatusOr<data::RleMask> back = MaskFromProto(p);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, m);
  EXPECT_TRUE(MaskFromProto(v1::RleMask())->empty());
  p.set_width(4);  // counts no longer sum to h * w
  EXPECT_EQ(MaskFromProto(p).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ToPrediction, CopiesTargetsAndMask) {
  v1::GroundResponse r;
  v1::Target* t = r.add_targets();
  t->mutable_box()->set_x1(1);
  t->mutable_box()->set_y1(2);
  t->mutable_box()->set_x2(3.5f);
  t->mutable_box()->set_y2(4);
  t->set_score(0.75f);
  t->set_range_m(12);
  t->set_radial_velocity_mps(-1);
  t->set_radar_point_count(4);
  absl::StatusOr<eval::Prediction> p = ToPrediction("s1", r);
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->id, "s1");
  ASSERT_EQ(p->targets.size(), 1u);
  EXPECT_EQ(p->targets[0].detection.box, (eval::Box{1, 2, 3.5, 4}));
  EXPECT_EQ(p->targets[0].detection.score, 0.75);
  EXPECT_EQ(p->targets[0].radar_point_count, 4);
  EXPECT_TRUE(p->mask.empty());
  // Floats are widened through their shortest decimal form: 0.9f -> 0.9.
  t->set_score(0.9f);
  t->mutable_box()->set_x1(0.1f);
  p = ToPrediction("s1", r);
  EXPECT_EQ(p->targets[0].detection.score, 0.9);
  EXPECT_EQ(p->targets[0].detection.box[0], 0.1);
}

// A server answering NaN: a malformed answer (the sample fails), never a detection that
// sorts undefined or a predictions line that cannot be read back.
TEST(ToPrediction, NonFiniteScoreOrBoxIsAnError) {
  for (int field = 0; field < 3; ++field) {
    v1::GroundResponse r;
    v1::Target* t = r.add_targets();
    t->mutable_box()->set_x2(3);
    t->mutable_box()->set_y2(4);
    t->set_score(0.5f);
    if (field == 0) t->set_score(std::nanf(""));
    if (field == 1) t->mutable_box()->set_x2(std::numeric_limits<float>::infinity());
    if (field == 2) t->mutable_box()->set_y1(std::nanf(""));
    absl::StatusOr<eval::Prediction> p = ToPrediction("s1", r);
    EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument) << field;
    EXPECT_THAT(std::string(p.status().message()), ::testing::HasSubstr("non-finite")) << field;
  }
}

TEST(MessageToJson, UsesProtoFieldNames) {
  v1::GroundResponse r;
  r.set_model_version("v1");
  r.mutable_timings()->set_queue_ms(1.5);
  const std::string j = MessageToJson(r, false);
  EXPECT_NE(j.find("\"model_version\":\"v1\""), std::string::npos) << j;
  EXPECT_NE(j.find("\"queue_ms\":1.5"), std::string::npos) << j;
}

}  // namespace
}  // namespace potamoi::client::rpc
