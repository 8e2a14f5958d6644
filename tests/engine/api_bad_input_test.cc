// Bad input never crashes the engine: every case returns a status (or drops and counts
// the bad radar points). Uses the reference fixture model (generated at test time).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "engine/api/engine.h"
#include "engine/post/box_decode.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/engine/api_test_util.h"
#include "tests/engine/model_rewrite.h"

namespace potamoi::engine {
namespace {

using ::potamoi::engine::testing::Fixtures;
using ::potamoi::engine::testing::ReadFile;
using ::potamoi::engine::testing::TempDir;

constexpr auto kInvalid = absl::StatusCode::kInvalidArgument;

// The answer the engine gives after a prompt check: the unchecked targets as the check
// should leave them, sorted again (stable) and cut at the score threshold.
// More than the test model's NMS survivors at a 1e-4 threshold: a check's answer and the
// expectation a test makes by hand from the unchecked answer then hold the same boxes.
constexpr int kEveryCandidate = 1000;

std::vector<GroundedTarget> SortedAndCut(std::vector<GroundedTarget> targets, float threshold) {
  std::stable_sort(
      targets.begin(), targets.end(),
      [](const GroundedTarget& x, const GroundedTarget& y) { return x.score > y.score; });
  std::erase_if(targets, [threshold](const GroundedTarget& t) { return !(t.score > threshold); });
  return targets;
}

// `got` holds the boxes, scores and `flags` of `want`, in its order.
void ExpectTargets(const std::vector<GroundedTarget>& got, const std::vector<GroundedTarget>& want,
                   std::initializer_list<bool GroundedTarget::*> flags) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].box, want[i].box) << i;
    EXPECT_FLOAT_EQ(got[i].score, want[i].score) << i;
    for (bool GroundedTarget::*flag : flags) EXPECT_EQ(got[i].*flag, want[i].*flag) << i;
  }
}

class ApiBadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fx_ = new Fixtures();
    if (!fx_->ok()) return;
    png_ = new std::string(ReadFile(fx_->path("image0.png")));
  }
  static void TearDownTestSuite() {
    delete png_;
    delete fx_;
  }
  void SetUp() override {
    ASSERT_TRUE(fx_->ok()) << "tools/reference/fixtures.py failed";
    auto m = LoadModel(fx_->path("model.safetensors"),
                       {.max_image_pixels = 1'000'000, .max_prompt_chars = 4096});
    ASSERT_TRUE(m.ok()) << m.status();
    model_ = *m;
    engine_ = std::make_unique<Engine>(model_, EngineOptions{.n_threads = 1, .max_batch_size = 2});
  }
  GroundInput Good() const {
    GroundInput in;
    in.image = {PixelFormat::kEncoded,
                {reinterpret_cast<const uint8_t*>(png_->data()), png_->size()}};
    in.points = points_;
    in.calibration = *MakeCalibration(
        std::vector<double>{86.4, 0, 96, 0, 86.4, 54, 0, 0, 1},
        std::vector<double>{0, -1, 0, 0.1, 0, 0, -1, 0.3, 1, 0, 0, -0.2, 0, 0, 0, 1});
    in.prompt = "the red buoy on the left";
    return in;
  }
  // A 192 x 108 frame of grey water with a red block on the left and a blue one on the
  // right, for the colour check.
  GroundInput RedAndBlue(uint8_t gain = 255) {
    frame_.assign(size_t{192} * 108 * 3, 0);
    for (int y = 0; y < 108; ++y) {
      for (int x = 0; x < 192; ++x) {
        const bool red = x >= 10 && x < 70 && y >= 30 && y < 80;
        const bool blue = x >= 120 && x < 180 && y >= 30 && y < 80;
        const std::array<int, 3> c = red    ? std::array{200, 40, 40}
                                     : blue ? std::array{30, 85, 170}
                                            : std::array{110, 120, 125};
        for (int k = 0; k < 3; ++k) frame_[(size_t{192} * y + x) * 3 + k] = c[k] * gain / 255;
      }
    }
    GroundInput in = Good();
    in.image = {PixelFormat::kRgb8, frame_, 192, 108};
    in.prompt = "the red boat";
    return in;
  }
  absl::StatusCode PrepareCode(const GroundInput& in) {
    return engine_->Prepare(in).status().code();
  }

  static inline Fixtures* fx_ = nullptr;
  static inline std::string* png_ = nullptr;
  std::shared_ptr<const Model> model_;
  std::unique_ptr<Engine> engine_;
  std::vector<RadarPoint> points_ = {{20, 1, 0.5f, 1, 10, -1}, {30, -2, 0, -1, 12, -1}};
  std::vector<uint8_t> frame_;
};

TEST_F(ApiBadInput, GoodInputRuns) {
  auto s = engine_->Prepare(Good());
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->points_dropped, 0);
  auto out = engine_->Run({&*s, 1}, RunOptions{});
  ASSERT_TRUE(out.ok()) << out.status();
}

// kBox reports every target with a point in its box from the box; kMask only those whose
// mask holds none; both decode the mask they need even when no mask is returned.
TEST_F(ApiBadInput, RadarRegionChoosesThePoints) {
  auto s = engine_->Prepare(Good());
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_FALSE(s->projected_points.empty());
  RunOptions o{.score_threshold = 1e-4f, .mask_mode = MaskMode::kNone};
  auto by_box = engine_->Run({&*s, 1}, o);
  o.radar_region = RadarRegion::kMask;
  auto by_mask = engine_->Run({&*s, 1}, o);
  ASSERT_TRUE(by_box.ok() && by_mask.ok());
  const auto& box_targets = (*by_box)[0].targets;
  ASSERT_EQ(box_targets.size(), (*by_mask)[0].targets.size());
  int with_points = 0;
  for (size_t i = 0; i < box_targets.size(); ++i) {
    const GroundedTarget& b = box_targets[i];
    const GroundedTarget& m = (*by_mask)[0].targets[i];
    EXPECT_EQ(b.box, m.box);
    bool point_in_box = false;
    for (const auto& p : s->projected_points) {
      point_in_box |= std::floor(p.u) >= std::floor(b.box[0] + 0.5f) &&
                      std::floor(p.u) < std::floor(b.box[2] + 0.5f) &&
                      std::floor(p.v) >= std::floor(b.box[1] + 0.5f) &&
                      std::floor(p.v) < std::floor(b.box[3] + 0.5f);
    }
    EXPECT_EQ(b.radar_point_count > 0, point_in_box) << "target " << i;
    EXPECT_EQ(b.radar_from_box, point_in_box) << "target " << i;
    EXPECT_EQ(m.radar_point_count > 0, point_in_box) << "target " << i;
    if (m.radar_from_box) {
      EXPECT_EQ(m.range_m, b.range_m) << "target " << i;
    }
    with_points += point_in_box;
  }
  EXPECT_GT(with_points, 0) << "no box holds a point: the test checks nothing";
}

// The fixture's points lie at about 20 and 30 m: "within 5 meters" contradicts every target
// with a radar answer, whose score drops by the check's factor; the rest keep theirs, and
// with the check off (or a prompt that states no constraint) nothing changes.
TEST_F(ApiBadInput, RadarCheckLowersTargetsThatContradictThePrompt) {
  GroundInput in = Good();
  in.prompt = "the red buoy within 5 meters";
  auto s = engine_->Prepare(in);
  ASSERT_TRUE(s.ok()) << s.status();
  RunOptions o{.score_threshold = 1e-4f,
               .max_targets = kEveryCandidate,
               .mask_mode = MaskMode::kNone,
               .color_check = false,
               .count_check = false};
  auto checked = engine_->Run({&*s, 1}, o);
  o.radar_check = false;
  auto unchecked = engine_->Run({&*s, 1}, o);
  ASSERT_TRUE(checked.ok() && unchecked.ok());
  const auto& before = (*unchecked)[0].targets;
  std::vector<GroundedTarget> lowered_by_hand = before;
  int with_points = 0;
  for (GroundedTarget& t : lowered_by_hand) {
    EXPECT_FALSE(t.radar_mismatch);
    t.radar_mismatch = t.radar_point_count > 0;
    with_points += t.radar_mismatch;
    if (t.radar_mismatch) t.score *= 0.1f;
  }
  const std::vector<GroundedTarget> expected = SortedAndCut(lowered_by_hand, o.score_threshold);
  const auto& after = (*checked)[0].targets;
  ExpectTargets(after, expected, {&GroundedTarget::radar_mismatch});
  const auto lowered = std::count_if(after.begin(), after.end(),
                                     [](const GroundedTarget& t) { return t.radar_mismatch; });
  EXPECT_GT(lowered, 0) << "no target has a radar answer: the test checks nothing";
  EXPECT_EQ((*checked)[0].radar_check_lowered, with_points);  // those cut included
  EXPECT_EQ((*unchecked)[0].radar_check_lowered, 0);
  for (const GroundedTarget& t : after) EXPECT_FALSE(t.radar_outside_order);  // no order asked

  // "the nearest": the targets with points outside the order get three tenths of their score.
  in.prompt = "the nearest red buoy";
  auto nearest = engine_->Prepare(in);
  ASSERT_TRUE(nearest.ok());
  o.radar_check = false;
  auto order_off = engine_->Run({&*nearest, 1}, o);
  o.radar_check = true;
  auto order_on = engine_->Run({&*nearest, 1}, o);
  ASSERT_TRUE(order_off.ok() && order_on.ok());
  int outside = 0;
  for (const GroundedTarget& t : (*order_on)[0].targets) {
    EXPECT_FALSE(t.radar_mismatch);
    if (!t.radar_outside_order) continue;
    ++outside;
    EXPECT_GT(t.radar_point_count, 0);
    const auto& off = (*order_off)[0].targets;
    EXPECT_TRUE(std::any_of(off.begin(), off.end(), [&](const GroundedTarget& u) {
      return u.box == t.box && u.score * 0.3f == t.score;
    }));
  }
  EXPECT_GT(outside, 0) << "no candidate outside the order: the test checks nothing";

  auto plain = engine_->Prepare(Good());  // "the red buoy on the left"
  ASSERT_TRUE(plain.ok());
  auto plain_unchecked = engine_->Run({&*plain, 1}, o);
  o.radar_check = true;
  auto plain_checked = engine_->Run({&*plain, 1}, o);
  ASSERT_TRUE(plain_checked.ok() && plain_unchecked.ok());
  const auto& p0 = (*plain_unchecked)[0].targets;
  const auto& p1 = (*plain_checked)[0].targets;
  ASSERT_EQ(p1.size(), p0.size());
  for (size_t i = 0; i < p0.size(); ++i) {
    EXPECT_EQ(p1[i].score, p0[i].score);
    EXPECT_FALSE(p1[i].radar_mismatch);
  }
}

// max_targets cuts the answer the checks made, it does not choose their candidates: with
// "the nearest" and "on the left" weighing each box against the others, the first k
// targets of a request for k are the first k of the full answer, masks included.
TEST_F(ApiBadInput, MaxTargetsCutsTheCheckedAnswer) {
  GroundInput in = Good();
  in.prompt = "the nearest red buoy on the left";
  auto s = engine_->Prepare(in);
  ASSERT_TRUE(s.ok()) << s.status();
  RunOptions o{.score_threshold = 1e-4f, .mask_mode = MaskMode::kPerTarget};
  auto full = engine_->Run({&*s, 1}, o);
  ASSERT_TRUE(full.ok()) << full.status();
  const std::vector<GroundedTarget>& all = (*full)[0].targets;
  ASSERT_GT(all.size(), 3u);
  EXPECT_GT((*full)[0].radar_check_lowered + (*full)[0].position_check_lowered, 0)
      << "no check moved a box: the test checks nothing";
  for (int k : {1, 2, 3}) {
    o.max_targets = k;
    auto cut = engine_->Run({&*s, 1}, o);
    ASSERT_TRUE(cut.ok()) << cut.status();
    const std::vector<GroundedTarget> want(all.begin(), all.begin() + k);
    ExpectTargets((*cut)[0].targets, want,
                  {&GroundedTarget::radar_outside_order, &GroundedTarget::position_mismatch});
    for (int i = 0; i < k; ++i) EXPECT_EQ((*cut)[0].targets[i].mask, want[i].mask) << k << " " << i;
  }
}

// "on the left": the targets whose box centre is outside the frame's left third get a
// tenth of their score; "the leftmost" lowers the candidates right of the first.
TEST_F(ApiBadInput, PositionCheckLowersTargetsOutsideTheNamedThird) {
  GroundInput in = Good();  // "the red buoy on the left"
  auto s = engine_->Prepare(in);
  ASSERT_TRUE(s.ok()) << s.status();
  RunOptions o{.score_threshold = 1e-4f,
               .max_targets = kEveryCandidate,
               .mask_mode = MaskMode::kNone,
               .radar_check = false,
               .color_check = false,
               .count_check = false};
  auto checked = engine_->Run({&*s, 1}, o);
  o.position_check = false;
  auto unchecked = engine_->Run({&*s, 1}, o);
  ASSERT_TRUE(checked.ok() && unchecked.ok());
  const float width = static_cast<float>(s->original_width);
  std::vector<GroundedTarget> lowered_by_hand = (*unchecked)[0].targets;
  int outside = 0;
  for (GroundedTarget& t : lowered_by_hand) {
    EXPECT_FALSE(t.position_mismatch);
    t.position_mismatch = 0.5f * (t.box[0] + t.box[2]) >= width / 3;
    outside += t.position_mismatch;
    if (t.position_mismatch) t.score *= 0.1f;
  }
  ExpectTargets((*checked)[0].targets, SortedAndCut(lowered_by_hand, o.score_threshold),
                {&GroundedTarget::position_mismatch, &GroundedTarget::position_outside_order});
  EXPECT_GT(outside, 0) << "no target outside the left third: the test checks nothing";
  EXPECT_EQ((*checked)[0].position_check_lowered, outside);
  EXPECT_EQ((*unchecked)[0].position_check_lowered, 0);

  in.prompt = "the leftmost red buoy";
  auto leftmost = engine_->Prepare(in);
  ASSERT_TRUE(leftmost.ok());
  auto order_off = engine_->Run({&*leftmost, 1}, o);
  o.position_check = true;
  auto order_on = engine_->Run({&*leftmost, 1}, o);
  ASSERT_TRUE(order_off.ok() && order_on.ok());
  const auto& off = (*order_off)[0].targets;
  ASSERT_FALSE(off.empty());
  // The candidates score at least a tenth of the best; the leftmost of them (the first
  // in the answer's order among equal centres) keeps its score.
  size_t kept = off.size();
  for (size_t i = 0; i < off.size(); ++i) {
    const float centre = off[i].box[0] + off[i].box[2];
    if (off[i].score >= 0.1f * off[0].score &&
        (kept == off.size() || centre < off[kept].box[0] + off[kept].box[2]))
      kept = i;
  }
  std::vector<GroundedTarget> ordered_by_hand = off;
  int lowered = 0;
  for (size_t i = 0; i < off.size(); ++i) {
    GroundedTarget& t = ordered_by_hand[i];
    t.position_outside_order = t.score >= 0.1f * off[0].score && i != kept;
    lowered += t.position_outside_order;
    if (t.position_outside_order) t.score *= 0.3f;
  }
  ExpectTargets((*order_on)[0].targets, SortedAndCut(ordered_by_hand, o.score_threshold),
                {&GroundedTarget::position_outside_order, &GroundedTarget::position_mismatch});
  EXPECT_GT(lowered, 0) << "one candidate only: the test checks nothing";
}

// "the red boat": the targets whose boxes hold clearly less red than the best candidates'
// get a tenth of their score, as post::CheckColors judges them on the frame resized to the
// model's input (the wiring is tested here, the rule in color_check_test); a prompt that
// names no colour, or a frame too dark for colours, lowers nothing.
TEST_F(ApiBadInput, ColorCheckLowersTargetsOfAnotherColour) {
  GroundInput in = RedAndBlue();
  auto s = engine_->Prepare(in);
  ASSERT_TRUE(s.ok()) << s.status();
  const post::ColorMap& map = s->color_map;
  ASSERT_FALSE(map.empty());
  EXPECT_DOUBLE_EQ(map.scale_x, map.width / 192.0);
  EXPECT_DOUBLE_EQ(map.scale_y, map.height / 108.0);
  cv::Mat frame(108, 192, CV_8UC3, frame_.data()), content;
  cv::resize(frame, content, cv::Size(map.width, map.height), 0, 0, cv::INTER_LINEAR);
  EXPECT_EQ(post::MapColor(content, post::ColorName::kRed, map.scale_x, map.scale_y).hits,
            map.hits);

  RunOptions o{.score_threshold = 1e-4f,
               .max_targets = kEveryCandidate,
               .mask_mode = MaskMode::kNone,
               .radar_check = false,
               .position_check = false,
               .count_check = false};
  auto checked = engine_->Run({&*s, 1}, o);
  o.color_check = false;
  auto unchecked = engine_->Run({&*s, 1}, o);
  ASSERT_TRUE(checked.ok() && unchecked.ok());
  std::vector<post::ColorAnswer> answers;
  for (const GroundedTarget& t : (*unchecked)[0].targets) answers.push_back({t.score, t.box});
  const std::vector<post::ColorVerdict> verdicts = post::CheckColors(map, answers);
  std::vector<GroundedTarget> lowered_by_hand = (*unchecked)[0].targets;
  int lowered = 0;
  for (size_t i = 0; i < answers.size(); ++i) {
    GroundedTarget& t = lowered_by_hand[i];
    EXPECT_FALSE(t.color_mismatch);
    t.color_mismatch = verdicts[i].mismatch;
    lowered += t.color_mismatch;
    t.score *= verdicts[i].factor;
  }
  ExpectTargets((*checked)[0].targets, SortedAndCut(lowered_by_hand, o.score_threshold),
                {&GroundedTarget::color_mismatch});
  EXPECT_GT(lowered, 0) << "no target lowered: the test checks nothing";
  EXPECT_LT(lowered, static_cast<int>(answers.size())) << "every target lowered";
  EXPECT_EQ((*checked)[0].color_check_lowered, lowered);
  EXPECT_EQ((*unchecked)[0].color_check_lowered, 0);

  // A request with the check off skips the map; the check then leaves the scores alone.
  in.map_colors = false;
  auto unmapped = engine_->Prepare(in);
  ASSERT_TRUE(unmapped.ok());
  EXPECT_TRUE(unmapped->color_map.empty());
  o.color_check = true;
  auto unmapped_checked = engine_->Run({&*unmapped, 1}, o);
  ASSERT_TRUE(unmapped_checked.ok());
  ExpectTargets((*unmapped_checked)[0].targets, (*unchecked)[0].targets,
                {&GroundedTarget::color_mismatch});
  EXPECT_EQ((*unmapped_checked)[0].color_check_lowered, 0);
  in.map_colors = true;

  in.prompt = "the boat";
  auto plain = engine_->Prepare(in);
  ASSERT_TRUE(plain.ok());
  EXPECT_TRUE(plain->color_map.empty());
  auto dark = engine_->Prepare(RedAndBlue(/*gain=*/40));
  ASSERT_TRUE(dark.ok());
  o.color_check = true;
  auto dark_checked = engine_->Run({&*dark, 1}, o);
  ASSERT_TRUE(dark_checked.ok());
  EXPECT_EQ((*dark_checked)[0].color_check_lowered, 0);

  PreparedSample broken = *s;
  broken.color_map.hits.pop_back();
  EXPECT_EQ(engine_->Run({&broken, 1}, o).status().code(), kInvalid);
}

// RunOptions::nested_suppression: on (the default) answers what SuppressNested, at the
// model's values (the engine's defaults: the test model has no rec_head.nested_* keys),
// makes of the answers with it off.
TEST_F(ApiBadInput, NestedSuppressionLowersPartsOfBetterScoredBoxes) {
  auto s = engine_->Prepare(Good());
  ASSERT_TRUE(s.ok()) << s.status();
  RunOptions o{
      .score_threshold = 1e-4f, .max_targets = kEveryCandidate, .mask_mode = MaskMode::kNone};
  o.radar_check = o.position_check = o.color_check = o.count_check = false;
  auto on = engine_->Run({&*s, 1}, o);
  o.nested_suppression = false;
  auto off = engine_->Run({&*s, 1}, o);
  ASSERT_TRUE(on.ok() && off.ok());
  std::vector<post::Detection> by_hand;
  for (const GroundedTarget& t : (*off)[0].targets) by_hand.push_back({t.box, t.score});
  const std::vector<post::Detection> unsuppressed = by_hand;
  post::SuppressNested(post::NestedSuppression{.factor = 0.6f}, o.score_threshold, &by_hand);
  const std::vector<GroundedTarget>& got = (*on)[0].targets;
  ASSERT_EQ(got.size(), by_hand.size());
  int lowered = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].box, by_hand[i].box) << i;
    EXPECT_FLOAT_EQ(got[i].score, by_hand[i].score) << i;
    lowered += std::none_of(unsuppressed.begin(), unsuppressed.end(), [&](const auto& d) {
      return d.box == by_hand[i].box && d.score == by_hand[i].score;
    });
  }
  EXPECT_GT(lowered, 0) << "nothing nested in the test frame: the test checks nothing";
}

// "the two red buoys" names two targets: those after the two best get half their score;
// "the red buoys" names no number and changes nothing.
TEST_F(ApiBadInput, CountCheckLowersTheTargetsAfterTheNamedNumber) {
  GroundInput in = Good();
  in.prompt = "the two red buoys";
  auto s = engine_->Prepare(in);
  ASSERT_TRUE(s.ok()) << s.status();
  RunOptions o{.score_threshold = 1e-4f,
               .max_targets = kEveryCandidate,
               .mask_mode = MaskMode::kNone,
               .color_check = false};
  auto checked = engine_->Run({&*s, 1}, o);
  o.count_check = false;
  auto unchecked = engine_->Run({&*s, 1}, o);
  ASSERT_TRUE(checked.ok() && unchecked.ok());
  const auto& before = (*unchecked)[0].targets;  // best first
  ASSERT_GT(before.size(), 2u) << "two targets or fewer: the check has nothing to lower";
  std::vector<GroundedTarget> lowered_by_hand = before;
  for (size_t i = 0; i < before.size(); ++i) {
    GroundedTarget& t = lowered_by_hand[i];
    EXPECT_FALSE(t.beyond_count);
    t.beyond_count = i >= 2;
    if (t.beyond_count) t.score *= 0.5f;
  }
  ExpectTargets((*checked)[0].targets, SortedAndCut(lowered_by_hand, o.score_threshold),
                {&GroundedTarget::beyond_count});
  EXPECT_EQ((*checked)[0].count_check_lowered, static_cast<int>(before.size()) - 2);

  in.prompt = "the red buoys";
  auto plural = engine_->Prepare(in);
  ASSERT_TRUE(plural.ok());
  o.count_check = true;
  auto plural_checked = engine_->Run({&*plural, 1}, o);
  ASSERT_TRUE(plural_checked.ok());
  EXPECT_EQ((*plural_checked)[0].count_check_lowered, 0);
}

// A model file may carry its own radar, position and colour check values (rec_head.radar_*,
// position_*, color_*, as export.py --radar-check / --position-check / --color-check write
// them); out-of-range
// ones are a load error that names the key.
TEST_F(ApiBadInput, CheckValuesComeFromTheModel) {
  TempDir dir("check_values");
  const auto rewrite = [&](const std::string& name, float value) {
    const std::string path = dir.path() + "/" + name + ".safetensors";
    EXPECT_TRUE(
        testing::RewriteConfig(fx_->path("model.safetensors"), path, [&](nlohmann::json& j) {
          j["rec_head"][name] = value;
        }).ok());
    return path;
  };
  struct Case {
    std::string key, prompt;
    bool RunOptions::*check;
    bool GroundedTarget::*mismatch;
    bool red_and_blue = false;  // the colour check's frame instead of the fixture's
    float factor = 0.5f;        // the value written, and the expected score factor
  };
  for (const Case& c : {Case{"radar_mismatch_factor", "the red buoy within 5 meters",
                             &RunOptions::radar_check, &GroundedTarget::radar_mismatch},
                        Case{"position_mismatch_factor", "the red buoy on the left",
                             &RunOptions::position_check, &GroundedTarget::position_mismatch},
                        Case{"color_mismatch_factor", "the red boat", &RunOptions::color_check,
                             &GroundedTarget::color_mismatch, true},
                        Case{"count_beyond_factor", "the red buoy", &RunOptions::count_check,
                             &GroundedTarget::beyond_count, false, 0.25f}}) {
    auto model = LoadModel(rewrite(c.key, c.factor), {});
    ASSERT_TRUE(model.ok()) << model.status();
    Engine engine(*model, EngineOptions{.n_threads = 1, .max_batch_size = 1});
    GroundInput in = c.red_and_blue ? RedAndBlue() : Good();
    in.prompt = c.prompt;
    auto s = engine.Prepare(in);
    ASSERT_TRUE(s.ok()) << s.status();
    RunOptions o{.score_threshold = 1e-4f, .mask_mode = MaskMode::kNone};
    o.radar_check = o.position_check = o.color_check = o.count_check = false;
    auto unchecked = engine.Run({&*s, 1}, o);
    o.*c.check = true;
    auto checked = engine.Run({&*s, 1}, o);
    ASSERT_TRUE(checked.ok() && unchecked.ok());
    int halved = 0;
    for (const GroundedTarget& t : (*checked)[0].targets) {
      if (!(t.*c.mismatch)) continue;
      ++halved;
      const bool found = std::any_of(
          (*unchecked)[0].targets.begin(), (*unchecked)[0].targets.end(),
          [&](const GroundedTarget& u) { return u.box == t.box && u.score * c.factor == t.score; });
      EXPECT_TRUE(found) << c.key << ": a marked target's score is not " << c.factor
                         << " x its unchecked one";
    }
    EXPECT_GT(halved, 0) << c.key;
  }

  for (const auto& [name, bad] :
       std::vector<std::pair<std::string, float>>{{"radar_mismatch_factor", 0.0f},
                                                  {"radar_order_factor", 1.5f},
                                                  {"radar_velocity_tolerance_mps", -1.0f},
                                                  {"radar_order_candidate_ratio", 2.0f},
                                                  {"radar_slow_factor", 0.0f},
                                                  {"radar_crossing_max_radial_mps", -1.0f},
                                                  {"position_mismatch_factor", 1.5f},
                                                  {"position_order_factor", 0.0f},
                                                  {"position_order_candidate_ratio", -1.0f},
                                                  {"color_mismatch_factor", 0.0f},
                                                  {"color_share_ratio", 1.5f},
                                                  {"color_min_share", -0.5f},
                                                  {"color_candidate_ratio", 2.0f},
                                                  {"count_beyond_factor", 0.0f}}) {
    auto refused = LoadModel(rewrite(name, bad), {});
    EXPECT_EQ(refused.status().code(), kInvalid) << name;
    EXPECT_THAT(std::string(refused.status().message()), ::testing::HasSubstr(name));
  }
}

// A request's mask threshold overrides the model's: a higher one never adds pixels.
TEST_F(ApiBadInput, MaskThresholdPerRequest) {
  auto s = engine_->Prepare(Good());
  ASSERT_TRUE(s.ok()) << s.status();
  const auto area = [&](float threshold) {
    auto out = engine_->Run({&*s, 1}, RunOptions{.mask_threshold = threshold});
    EXPECT_TRUE(out.ok()) << out.status();
    const std::vector<uint8_t> m = data::DecodeMask((*out)[0].mask);
    return std::count(m.begin(), m.end(), 1);
  };
  const auto low = area(1e-6f), mid = area(0.5f), high = area(0.999999f);
  EXPECT_GE(low, mid);
  EXPECT_GE(mid, high);
  EXPECT_GT(low, high) << "the thresholds made no difference: the test checks nothing";
  EXPECT_EQ(area(0), area(GetModelInfo(*model_).mask_threshold));
}

// A request's NMS IoU threshold overrides the model's: a lower one never keeps more boxes,
// and 0 is the model's own (ModelInfo.nms_iou_threshold).
TEST_F(ApiBadInput, NmsIouThresholdPerRequest) {
  auto s = engine_->Prepare(Good());
  ASSERT_TRUE(s.ok()) << s.status();
  const auto boxes = [&](float iou) {
    auto out = engine_->Run({&*s, 1}, RunOptions{.score_threshold = 0.001f,
                                                 .nms_iou_threshold = iou,
                                                 .mask_mode = MaskMode::kNone});
    EXPECT_TRUE(out.ok()) << out.status();
    std::vector<std::array<float, 4>> b;
    for (const auto& t : (*out)[0].targets) b.push_back(t.box);
    return b;
  };
  const auto low = boxes(0.3f), mid = boxes(0.6f), high = boxes(1.0f);
  EXPECT_LE(low.size(), mid.size());
  EXPECT_LE(mid.size(), high.size());
  EXPECT_LT(low.size(), high.size())
      << "the thresholds made no difference: the test checks nothing";
  EXPECT_EQ(boxes(0), boxes(GetModelInfo(*model_).nms_iou_threshold));
}

// A request's score threshold overrides the model's: a higher one never keeps more boxes,
// and 0 is the model's own (ModelInfo.score_threshold).
TEST_F(ApiBadInput, ScoreThresholdPerRequest) {
  auto s = engine_->Prepare(Good());
  ASSERT_TRUE(s.ok()) << s.status();
  const auto scores = [&](float min_score) {
    auto out = engine_->Run({&*s, 1},
                            RunOptions{.score_threshold = min_score, .mask_mode = MaskMode::kNone});
    EXPECT_TRUE(out.ok()) << out.status();
    std::vector<float> v;
    for (const auto& t : (*out)[0].targets) v.push_back(t.score);
    return v;
  };
  const std::vector<float> all = scores(1e-6f);
  ASSERT_GE(all.size(), 2u) << "the fixture model keeps too few boxes to test with";
  const float between = (all.front() + all.back()) / 2;  // scores come best first
  const std::vector<float> some = scores(between);
  EXPECT_LT(some.size(), all.size());
  for (const float v : some) EXPECT_GT(v, between);
  EXPECT_EQ(scores(0), scores(GetModelInfo(*model_).score_threshold));

  // A model file that carries rec_head.score_threshold (as calibrate_score.py's export
  // writes it) answers requests that name none with it.
  TempDir dir("score_threshold");
  const std::string path = dir.path() + "/model.safetensors";
  ASSERT_TRUE(testing::RewriteConfig(fx_->path("model.safetensors"), path, [&](nlohmann::json& j) {
                j["rec_head"]["score_threshold"] = between;
              }).ok());
  auto calibrated = LoadModel(path, {});
  ASSERT_TRUE(calibrated.ok()) << calibrated.status();
  EXPECT_FLOAT_EQ(GetModelInfo(**calibrated).score_threshold, between);
  Engine engine(*calibrated, EngineOptions{.n_threads = 1, .max_batch_size = 1});
  auto prepared = engine.Prepare(Good());
  ASSERT_TRUE(prepared.ok()) << prepared.status();
  auto out = engine.Run({&*prepared, 1}, RunOptions{.mask_mode = MaskMode::kNone});
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ((*out)[0].targets.size(), some.size());
}

TEST_F(ApiBadInput, Prompts) {
  GroundInput in = Good();
  in.prompt = "";
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in.prompt = " \t\n ";
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in.prompt = "\u3000\u3000";  // ideographic spaces: nothing left once normalised
  EXPECT_NE(engine_->Prepare(in).status().message().find("nothing left to read"),
            std::string::npos);
  // Kept by ALBERT's normalisation, dropped by SentencePiece's: the network would have
  // read [CLS] [SEP] alone and answered as if prompted.
  // NUL, which SentencePiece reads as an unknown piece, is no text either.
  for (const std::string& unreadable :
       {std::string("\x01\x02"), std::string("\x7f\x1b"), std::string("\u200b\ufeff"),
        std::string(1, '\0'), std::string("\0\0\0", 3), std::string("\0\x01", 2)}) {
    in.prompt = unreadable;
    EXPECT_EQ(PrepareCode(in), kInvalid) << in.prompt;
    EXPECT_EQ(engine_->CheckPrompt(in.prompt).code(), absl::StatusCode::kInvalidArgument);
  }
  EXPECT_TRUE(engine_->CheckPrompt("the \x01 boat").ok());
  in.prompt = std::string(10000, 'x');
  EXPECT_EQ(PrepareCode(in), kInvalid);  // over max_prompt_chars (4096)
  in.prompt = "bad \xff utf-8";
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in.prompt = std::string("nul\0inside", 10);
  EXPECT_TRUE(engine_->Prepare(in).ok());
}

TEST_F(ApiBadInput, LongPromptWithLargerCapIsTruncated) {
  auto m = LoadModel(fx_->path("model.safetensors"), {.max_prompt_chars = 20000});
  ASSERT_TRUE(m.ok());
  Engine engine(*m, {});
  GroundInput in = Good();
  std::string words;
  while (words.size() < 10000) words += "the red boat ";
  in.prompt = words.substr(0, 10000);
  auto s = engine.Prepare(in);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(s->prompt_truncated);
  EXPECT_EQ(static_cast<int>(s->token_ids.size()), engine.info().max_tokens);
  auto out = engine.Run({&*s, 1}, RunOptions{});
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_TRUE((*out)[0].prompt_truncated);
}

TEST_F(ApiBadInput, NonFinitePointsAreDroppedAndCounted) {
  GroundInput in = Good();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<RadarPoint> pts = points_;
  pts.push_back({nan, 0, 0, 0, 0, -1});
  pts.push_back({10, inf, 0, 0, 0, -1});
  pts.push_back({10, 0, 0, nan, 0, -1});
  pts.push_back({10, 0, 0, 0, -inf, -1});
  pts.push_back({10, 0, 0, 0, 0, nan});
  pts.push_back({-10, 0, 0, 0, 0, -1});  // behind the camera
  in.points = pts;
  auto s = engine_->Prepare(in);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->points_dropped, 6);
  EXPECT_EQ(s->projected_points.size(), 2u);
  for (float v : s->rvp) ASSERT_TRUE(std::isfinite(v));
  auto out = engine_->Run({&*s, 1}, RunOptions{.mask_mode = MaskMode::kPerTarget});
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ((*out)[0].points_dropped, 6);
}

// Finite but absurd values (one radar point at 1e38 m/s) once overflowed the radar
// encoder and blanked the answer; such points are dropped, so the answer is unchanged.
TEST_F(ApiBadInput, AbsurdPointsAreDroppedAndLeaveTheAnswerUnchanged) {
  const RunOptions options{.score_threshold = 1e-6f, .mask_mode = MaskMode::kPerTarget};
  auto clean = engine_->Prepare(Good());
  ASSERT_TRUE(clean.ok()) << clean.status();
  auto want = engine_->Run({&*clean, 1}, options);
  ASSERT_TRUE(want.ok()) << want.status();
  ASSERT_FALSE((*want)[0].targets.empty()) << "the threshold should keep some boxes";

  GroundInput in = Good();
  std::vector<RadarPoint> pts = points_;
  // Each in the image at its own pixel, so a kept one would change the map.
  pts.push_back({25, 3, 0, 1e38f, 10, -1});
  pts.push_back({25, -4, 0, 1, -3e30f, -1});
  pts.push_back({25, 6, 0, 1, 10, 5e20f});
  pts.push_back({2e7f, 0, 0, 0, 0, -1});
  in.points = pts;
  auto s = engine_->Prepare(in);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->points_dropped, 4);
  EXPECT_EQ(s->rvp, clean->rvp);
  auto got = engine_->Run({&*s, 1}, options);
  ASSERT_TRUE(got.ok()) << got.status();
  const auto& a = (*got)[0];
  const auto& b = (*want)[0];
  EXPECT_EQ(a.points_dropped, 4);
  ASSERT_EQ(a.targets.size(), b.targets.size());
  for (size_t i = 0; i < a.targets.size(); ++i) {
    EXPECT_EQ(a.targets[i].box, b.targets[i].box) << i;
    EXPECT_EQ(a.targets[i].score, b.targets[i].score) << i;
    EXPECT_EQ(a.targets[i].range_m, b.targets[i].range_m) << i;
  }
}

TEST_F(ApiBadInput, Calibration) {
  GroundInput in = Good();
  in.calibration.intrinsics[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in = Good();
  in.calibration.radar_to_camera[7] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in = Good();
  in.calibration.intrinsics = {};  // all zero (a default Calibration): singular
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in = Good();
  in.calibration.intrinsics[8] = -1;  // invertible, but it would mirror the points
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in = Good();
  in.calibration.intrinsics[6] = 0.01f;
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in = Good();
  in.calibration.radar_to_camera[15] = 0;  // not a 4x4 rigid transform
  EXPECT_EQ(PrepareCode(in), kInvalid);
  // Without points the calibration is not used, so it is not checked.
  in.points = {};
  EXPECT_TRUE(engine_->Prepare(in).ok());
  // Wrong shapes arrive through MakeCalibration.
  EXPECT_EQ(MakeCalibration(std::vector<double>(4, 1), std::vector<double>(16, 0)).status().code(),
            kInvalid);
  EXPECT_EQ(MakeCalibration(std::vector<double>(9, 1), std::vector<double>(9, 0)).status().code(),
            kInvalid);
  EXPECT_EQ(MakeCalibration({}, {}).status().code(), kInvalid);
}

TEST_F(ApiBadInput, Images) {
  GroundInput in = Good();
  in.image = {PixelFormat::kEncoded, {}};
  EXPECT_EQ(PrepareCode(in), kInvalid);
  const std::string junk(1000, '\x42');
  in.image.bytes = {reinterpret_cast<const uint8_t*>(junk.data()), junk.size()};
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in.image.bytes = {reinterpret_cast<const uint8_t*>(png_->data()), png_->size() / 3};
  EXPECT_EQ(PrepareCode(in), kInvalid);  // truncated PNG
  std::vector<uint8_t> big;
  cv::imencode(".png", cv::Mat(1001, 1000, CV_8UC3, cv::Scalar(1, 2, 3)), big);
  in.image.bytes = big;
  EXPECT_EQ(PrepareCode(in), kInvalid);  // over max_image_pixels (1,000,000)
  // A side over kMaxImageSide is refused even within the pixel cap; the longest is fine.
  const std::vector<uint8_t> column((kMaxImageSide + 1) * 3, 9);
  in.image = {PixelFormat::kRgb8, column, 1, kMaxImageSide + 1};
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in.image = {PixelFormat::kRgb8, {column.data(), column.size() - 3}, 1, kMaxImageSide};
  EXPECT_TRUE(engine_->Prepare(in).ok());
  std::vector<uint8_t> raw(30 * 20 * 3, 9);
  in.image = {PixelFormat::kRgb8, raw, 30, 20};
  EXPECT_TRUE(engine_->Prepare(in).ok());
  in.image = {PixelFormat::kBgr8, raw, 31, 20};
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in.image = {PixelFormat::kRgb8, {}, 0, 0};
  EXPECT_EQ(PrepareCode(in), kInvalid);
  in.image = {static_cast<PixelFormat>(42), raw, 30, 20};
  EXPECT_EQ(PrepareCode(in), kInvalid);
}

TEST_F(ApiBadInput, RunRejectsBadBatchesAndOptions) {
  auto s = engine_->Prepare(Good());
  ASSERT_TRUE(s.ok());
  std::vector<PreparedSample> three(3);
  EXPECT_EQ(engine_->Run(three, RunOptions{}).status().code(), kInvalid);  // > max_batch_size
  auto empty = engine_->Run({}, RunOptions{});
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->empty());
  const PreparedSample& good = *s;
  for (RunOptions o :
       {RunOptions{.score_threshold = std::nanf("")}, RunOptions{.score_threshold = 2},
        RunOptions{.score_threshold = -0.5f}, RunOptions{.nms_iou_threshold = -1},
        RunOptions{.nms_iou_threshold = 1.5f}, RunOptions{.nms_iou_threshold = std::nanf("")},
        RunOptions{.max_targets = -1}, RunOptions{.mask_threshold = 1},
        RunOptions{.mask_threshold = -0.1f}, RunOptions{.mask_threshold = std::nanf("")},
        RunOptions{.radar_region = static_cast<RadarRegion>(9)}}) {
    EXPECT_EQ(engine_->Run({&good, 1}, o).status().code(), kInvalid);
  }
  std::vector<RunOptions> two(2);
  EXPECT_EQ(engine_->Run({&good, 1}, two).status().code(), kInvalid);
  PreparedSample bad = good;
  bad.image.resize(10);
  EXPECT_EQ(engine_->Run({&bad, 1}, RunOptions{}).status().code(), kInvalid);
  bad = good;
  bad.rvp.clear();
  EXPECT_EQ(engine_->Run({&bad, 1}, RunOptions{}).status().code(), kInvalid);
  bad = good;
  bad.token_ids = {2, 99999, 3};
  EXPECT_EQ(engine_->Run({&bad, 1}, RunOptions{}).status().code(), kInvalid);
  bad = good;
  bad.token_ids.assign(500, 5);
  EXPECT_EQ(engine_->Run({&bad, 1}, RunOptions{}).status().code(), kInvalid);
  bad = good;
  bad.original_width = 0;
  EXPECT_EQ(engine_->Run({&bad, 1}, RunOptions{}).status().code(), kInvalid);
  bad = good;
  bad.original_height = 2'000'000'000;  // the mask decode would allocate per row
  EXPECT_EQ(engine_->Run({&bad, 1}, RunOptions{}).status().code(), kInvalid);
  ASSERT_FALSE(good.projected_points.empty());
  for (const PreparedSample::ProjectedPoint p :
       {PreparedSample::ProjectedPoint{std::nanf(""), 1, 10, 0},
        PreparedSample::ProjectedPoint{1, 1e20f, 10, 0},
        PreparedSample::ProjectedPoint{-1, 1, 10, 0},
        PreparedSample::ProjectedPoint{1, 1, std::numeric_limits<float>::infinity(), 0},
        PreparedSample::ProjectedPoint{1, 1, 10, std::nanf("")}}) {
    bad = good;
    bad.projected_points[0] = p;
    EXPECT_EQ(engine_->Run({&bad, 1}, RunOptions{}).status().code(), kInvalid);
  }
  // Still usable afterwards; max_targets 0 gives no targets.
  auto out = engine_->Run({&good, 1}, RunOptions{.max_targets = 0});
  ASSERT_TRUE(out.ok());
  EXPECT_TRUE((*out)[0].targets.empty());
}

// The prompt cache is keyed by the prompt: a sample whose ids are not its prompt's must not
// leave its text features behind for the next request with that prompt.
TEST_F(ApiBadInput, SampleWithOtherIdsThanItsPromptDoesNotPoisonTheCache) {
  GroundInput in = Good();
  in.prompt = "the boat that only this test asks for";
  auto s = engine_->Prepare(in);
  ASSERT_TRUE(s.ok());
  // The prompt checks read the prompt, which the uncached sample lacks: network scores.
  const RunOptions network{.score_threshold = 0.001f,
                           .radar_check = false,
                           .position_check = false,
                           .color_check = false,
                           .count_check = false};
  PreparedSample uncached = *s;  // no prompt: encoded from its ids, the cache untouched
  uncached.prompt.clear();
  auto expected = engine_->Run({&uncached, 1}, network);
  ASSERT_TRUE(expected.ok());
  PreparedSample edited = *s;  // the prompt's text, other ids: encoded first
  for (size_t i = 1; i + 1 < edited.token_ids.size(); ++i) edited.token_ids[i] = 7;
  ASSERT_NE(edited.token_ids, s->token_ids);
  ASSERT_TRUE(engine_->Run({&edited, 1}, RunOptions{}).ok());
  auto got = engine_->Run({&*s, 1}, network);
  ASSERT_TRUE(got.ok());
  ASSERT_FALSE((*expected)[0].targets.empty());
  ASSERT_EQ((*got)[0].targets.size(), (*expected)[0].targets.size());
  for (size_t i = 0; i < (*got)[0].targets.size(); ++i)
    EXPECT_EQ((*got)[0].targets[i].score, (*expected)[0].targets[i].score) << i;
}

TEST_F(ApiBadInput, EngineTooLargeToAllocateIsAnErrorNotACrash) {
  Engine huge(model_, EngineOptions{.n_threads = 1, .max_batch_size = 1 << 30});
  EXPECT_EQ(huge.Prepare(Good()).status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(huge.Run({}, RunOptions{}).status().code(), absl::StatusCode::kResourceExhausted);
}

TEST_F(ApiBadInput, TokenizerLargerThanTheEmbeddingIsALoadError) {
  // Consistent tensors for a 10-piece vocabulary, but the fixture's larger tokenizer.
  constexpr int kVocab = 10;
  TempDir dir("small_vocab");
  const std::string path = dir.path() + "/model.safetensors";
  ASSERT_TRUE(testing::RewriteModel(fx_->path("model.safetensors"), path,
                                    [&](WeightWriter& w, const WeightFile& src) {
                                      auto j = nlohmann::json::parse(src.metadata().at("config"));
                                      j["text_encoder"]["vocab_size"] = kVocab;
                                      w.SetMetadata("config", j.dump());
                                      const auto& embd = src.entries().at("txt.tok_embd.weight");
                                      const int64_t width = embd.dims.at(1);
                                      w.AddF32(
                                          "txt.tok_embd.weight", {kVocab, width},
                                          std::vector<float>(embd.f32.begin(),
                                                             embd.f32.begin() + kVocab * width));
                                    })
                  .ok());
  auto m = LoadModel(path, {});
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), kInvalid);
  EXPECT_THAT(std::string(m.status().message()),
              ::testing::HasSubstr("text_encoder.vocab_size is 10"));
}

TEST(ApiModel, LoadErrorsAndNullModel) {
  EXPECT_EQ(LoadModel("/nonexistent/model.safetensors", {}).status().code(),
            absl::StatusCode::kNotFound);
  ::potamoi::engine::testing::TempDir dir("badmodel");
  const std::string path = dir.path() + "/junk.safetensors";
  std::ofstream(path) << "this is not a safetensors file at all";
  const auto code = LoadModel(path, {}).status().code();
  EXPECT_TRUE(code == absl::StatusCode::kDataLoss || code == kInvalid) << code;
  Engine engine(nullptr, {});
  EXPECT_EQ(engine.Prepare(GroundInput{}).status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(engine.Run({}, RunOptions{}).status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(engine.info().input_width, 0);
}

}  // namespace
}  // namespace potamoi::engine
