// engine/post against the reference's decode.py on the fixture's head outputs, plus RLE
// and per-target statistics.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "data/rle.h"
#include "engine/post/box_decode.h"
#include "engine/post/mask_decode.h"
#include "engine/post/radar_cluster.h"
#include "gtest/gtest.h"
#include "opencv2/imgproc.hpp"
#include "tests/engine/api_test_util.h"

namespace potamoi::engine::post {
namespace {

using ::potamoi::engine::testing::Fixtures;

class PostFixture : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { fx_ = new Fixtures(); }
  static void TearDownTestSuite() { delete fx_; }
  void SetUp() override { ASSERT_TRUE(fx_->ok()) << "tools/reference/fixtures.py failed"; }

  static pre::ResizeGeometry Geometry(int b) {
    pre::PreprocessConfig c;
    c.input_h = c.input_w = 128;  // the `tiny` config
    const auto hw = fx_->index["decode"][b]["orig_hw"];
    return pre::ComputeGeometry(c, hw[1].get<int>(), hw[0].get<int>());
  }
  static inline Fixtures* fx_ = nullptr;
};

TEST_F(PostFixture, BoxesMatchReference) {
  std::vector<std::vector<float>> rec(4);
  for (int l = 0; l < 4; ++l) rec[l] = fx_->outputs.Values<float>("rec" + std::to_string(l));
  BoxDecoder decoder;
  for (int b = 0; b < 2; ++b) {
    std::vector<LevelView> levels;
    for (int l = 0; l < 4; ++l) {
      const auto& s = fx_->outputs.Get("rec" + std::to_string(l)).shape;
      const int64_t per = s[1] * s[2] * s[3];
      levels.push_back({rec[l].data() + b * per, static_cast<int>(s[1]), static_cast<int>(s[2]),
                        static_cast<int>(s[3])});
    }
    const auto& p = fx_->index["decode"][b];
    const auto& n = p["nested"];
    BoxDecodeOptions options{p["score_thr"].get<float>(),
                             p["iou_thr"].get<float>(),
                             p["max_det"].get<int>(),
                             {n["factor"].get<float>(), n["cover"].get<float>(),
                              n["area_ratio"].get<float>(), n["score_ratio"].get<float>()}};
    std::vector<Detection> dets;
    decoder.Decode(levels, 16, Geometry(b), options, &dets);
    const auto ref = fx_->outputs.Values<float>("decode" + std::to_string(b) + ".boxes");
    const auto ref_scores = fx_->outputs.Values<float>("decode" + std::to_string(b) + ".scores");
    ASSERT_EQ(dets.size() * 4, ref.size()) << "sample " << b;
    ASSERT_GT(dets.size(), 0u);
    for (size_t i = 0; i < dets.size(); ++i) {
      for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(dets[i].box[k], ref[i * 4 + k], 1e-4 * (1 + std::abs(ref[i * 4 + k])))
            << "sample " << b << " box " << i << " coord " << k;
      }
      EXPECT_NEAR(dets[i].score, ref_scores[i], 1e-6) << "sample " << b << " box " << i;
    }
  }
}

TEST_F(PostFixture, UnionMaskMatchesReference) {
  const auto seg = fx_->outputs.Values<float>("seg");
  const auto& s = fx_->outputs.Get("seg").shape;
  MaskDecoder masks;
  for (int b = 0; b < 2; ++b) {
    masks.DecodeUnion(seg.data() + b * s[1] * s[2] * s[3], static_cast<int>(s[1]), Geometry(b));
    const auto ref = fx_->outputs.Values<uint8_t>("decode" + std::to_string(b) + ".mask");
    const std::vector<uint8_t> m = masks.RowMajor();
    ASSERT_EQ(m.size(), ref.size());
    int64_t diff = 0, fg = 0;
    for (size_t i = 0; i < ref.size(); ++i) {
      diff += m[i] != ref[i];
      fg += ref[i] != 0;
    }
    EXPECT_EQ(diff, 0) << "sample " << b;
    EXPECT_GT(fg, 0) << "sample " << b;
    EXPECT_EQ(masks.UnionRle(), data::EncodeMask(ref.data(), masks.height(), masks.width()))
        << "sample " << b;
  }
}

// Per-target RLE = data::EncodeMask of the union with everything outside the box cleared.
TEST(MaskDecoder, TargetRleIsUnionInsideBox) {
  std::mt19937 rng(7);
  pre::PreprocessConfig c;
  c.input_h = c.input_w = 16;
  const pre::ResizeGeometry g = pre::ComputeGeometry(c, 23, 17);
  std::vector<float> seg(2 * 16 * 16);
  for (auto& v : seg) v = std::uniform_real_distribution<float>(-1, 1)(rng);
  MaskDecoder masks;
  masks.DecodeUnion(seg.data(), 2, g);
  const std::vector<uint8_t> u = masks.RowMajor();
  const int w = masks.width(), h = masks.height();
  EXPECT_EQ(masks.UnionRle(), data::EncodeMask(u.data(), h, w));
  const std::vector<std::array<float, 4>> boxes = {
      {0, 0, 23, 17},     {2.4f, 3.6f, 10.5f, 12.49f}, {-5, -5, 100, 100}, {5, 5, 5, 9},
      {22.6f, 0, 23, 17}, {0, 16.7f, 23, 17},          {7, 7, 3, 3}};
  for (const auto& box : boxes) {
    const auto p = MaskDecoder::BoxPixels(box, w, h);
    std::vector<uint8_t> ref(h * w, 0);
    for (int y = p[1]; y < p[3]; ++y) {
      for (int x = p[0]; x < p[2]; ++x) ref[y * w + x] = u[y * w + x];
    }
    EXPECT_EQ(masks.TargetRle(box), data::EncodeMask(ref.data(), h, w))
        << box[0] << "," << box[1] << "," << box[2] << "," << box[3];
  }
}

// The replicated-run mask equals cv::resize(INTER_NEAREST) of the argmax, for up- and
// downscales and letterbox crops, all-background and all-foreground included.
TEST(MaskDecoder, MatchesOpenCvNearestResize) {
  std::mt19937 rng(3);
  const std::vector<std::array<int, 2>> origs = {{1920, 1080}, {1280, 720}, {23, 17},    {64, 64},
                                                 {640, 480},   {7, 300},    {1000, 999}, {3, 2}};
  for (const auto mode : {pre::ResizeMode::kStretch, pre::ResizeMode::kLetterbox}) {
    for (const int in : {64, 128, 256, 640}) {
      for (const auto& o : origs) {
        pre::PreprocessConfig c;
        c.input_h = c.input_w = in;
        c.resize = mode;
        const pre::ResizeGeometry g = pre::ComputeGeometry(c, o[0], o[1]);
        std::vector<float> seg(2 * in * in);
        // Blobs: runs of several pixels, so run merging across columns is exercised.
        for (int y = 0; y < in; ++y) {
          for (int x = 0; x < in; ++x) {
            seg[in * in + y * in + x] = std::sin(x * 0.37f + (rng() % 3)) * std::cos(y * 0.21f);
          }
        }
        MaskDecoder masks;
        masks.DecodeUnion(seg.data(), 2, g);
        cv::Mat arg(in, in, CV_8UC1);
        for (int i = 0; i < in * in; ++i) arg.data[i] = seg[in * in + i] > seg[i] ? 1 : 0;
        cv::Mat want;
        cv::resize(arg(cv::Rect(g.pad_x, g.pad_y, g.content_w, g.content_h)), want,
                   cv::Size(o[0], o[1]), 0, 0, cv::INTER_NEAREST);
        const std::vector<uint8_t> got = masks.RowMajor();
        ASSERT_EQ(got.size(), want.total());
        EXPECT_EQ(std::memcmp(got.data(), want.data, got.size()), 0)
            << in << " -> " << o[0] << "x" << o[1] << " mode " << static_cast<int>(mode);
        EXPECT_EQ(masks.UnionRle(), data::EncodeMask(want.data, o[1], o[0]))
            << in << " -> " << o[0] << "x" << o[1];
      }
    }
  }
  // All background and all foreground.
  pre::PreprocessConfig c;
  c.input_h = c.input_w = 8;
  const pre::ResizeGeometry g = pre::ComputeGeometry(c, 13, 9);
  std::vector<float> seg(2 * 64, 0.0f);  // ties: background
  MaskDecoder masks;
  masks.DecodeUnion(seg.data(), 2, g);
  EXPECT_EQ(masks.UnionRle().counts, (std::vector<uint32_t>{13 * 9}));
  std::fill(seg.begin() + 64, seg.end(), 1.0f);
  masks.DecodeUnion(seg.data(), 2, g);
  EXPECT_EQ(masks.UnionRle().counts, (std::vector<uint32_t>{0, 13 * 9}));
}

// Foreground where softmax(l)[1] > t. Row 0 columns 0..3: p = 0.4; row 1: equal logits,
// p = 0.5 exactly; the rest: p = 0.0067. The argmax (t = 0.5) keeps ties as background.
TEST(MaskDecoder, ThresholdOnForegroundProbability) {
  pre::PreprocessConfig c;
  c.input_h = c.input_w = 8;
  const pre::ResizeGeometry g = pre::ComputeGeometry(c, 8, 8);
  std::vector<float> seg(2 * 64, 0.0f);
  for (int p = 16; p < 64; ++p) seg[64 + p] = -5.0f;
  for (int x = 0; x < 4; ++x) seg[64 + x] = static_cast<float>(std::log(0.4 / 0.6));
  for (int x = 4; x < 8; ++x) seg[64 + x] = -5.0f;
  MaskDecoder masks;
  const auto fg_pixels = [&] {
    const std::vector<uint8_t> m = masks.RowMajor();
    return std::count(m.begin(), m.end(), 1);
  };
  masks.DecodeUnion(seg.data(), 2, g, 0.5f);
  EXPECT_EQ(fg_pixels(), 0);
  masks.DecodeUnion(seg.data(), 2, g, 0.45f);
  EXPECT_EQ(fg_pixels(), 8);
  EXPECT_TRUE(masks.At(0, 1) && masks.At(7, 1) && !masks.At(0, 0));
  masks.DecodeUnion(seg.data(), 2, g, 0.3f);
  EXPECT_EQ(fg_pixels(), 12);
  EXPECT_TRUE(masks.At(0, 0) && masks.At(3, 0) && !masks.At(4, 0) && !masks.At(0, 2));
  masks.DecodeUnion(seg.data(), 2, g, 0.001f);
  EXPECT_EQ(fg_pixels(), 64);
}

TEST(MaskDecoder, TargetRadarUsesTheNearestClusterInsideTheMask) {
  pre::PreprocessConfig c;
  c.input_h = c.input_w = 8;
  const pre::ResizeGeometry g = pre::ComputeGeometry(c, 8, 8);
  std::vector<float> seg(2 * 64, 0);
  for (int y = 2; y < 6; ++y) {
    for (int x = 2; x < 6; ++x) seg[64 + y * 8 + x] = 1;  // foreground square
  }
  MaskDecoder masks;
  masks.DecodeUnion(seg.data(), 2, g);
  std::vector<PreparedSample::ProjectedPoint> pts = {{2.5f, 2.5f, 10, -1},   {3.9f, 5.9f, 20, -3},
                                                     {4.0f, 4.0f, 20.5f, 5}, {5.2f, 3.3f, 30, 1},
                                                     {1.5f, 2.5f, 20, 99},   // outside the mask
                                                     {6.5f, 6.5f, 99, 99}};  // outside
  // In the mask: 10 (alone), {20, 20.5}, 30 (alone): the pair is the nearest cluster.
  TargetRadar r = masks.TargetRadarStats({0, 0, 8, 8}, pts);
  EXPECT_EQ(r.count, 2);
  EXPECT_FLOAT_EQ(r.range_m, 20.25f);
  EXPECT_FLOAT_EQ(r.velocity_mps, 1);  // (-3 + 5) / 2
  EXPECT_FALSE(r.from_box);
  r = masks.TargetRadarStats({2, 2, 4, 4}, pts);  // one point: it is the answer
  EXPECT_EQ(r.count, 1);
  EXPECT_FLOAT_EQ(r.range_m, 10);
  EXPECT_FALSE(r.from_box);
  // No mask pixel in this box: the points inside the box are used, and it says so.
  r = masks.TargetRadarStats({6, 6, 8, 8}, pts);
  EXPECT_EQ(r.count, 1);
  EXPECT_TRUE(r.from_box);
  EXPECT_FLOAT_EQ(r.range_m, 99);
  r = masks.TargetRadarStats({0, 6, 2, 8}, pts);  // no mask and no point
  EXPECT_EQ(r.count, 0);
  EXPECT_FALSE(r.from_box);
  EXPECT_EQ(r.range_m, 0);

  // The box alone: the point at (1.5, 2.5) outside the mask joins the pair at 20 m.
  std::vector<RadarReturn> scratch;
  r = BoxRadarStats({0, 0, 8, 8}, pts, 8, 8, &scratch);
  EXPECT_EQ(r.count, 3);
  EXPECT_FLOAT_EQ(r.range_m, 20);
  EXPECT_FLOAT_EQ(r.velocity_mps, 5);  // median of -3, 5, 99
  EXPECT_TRUE(r.from_box);
  r = BoxRadarStats({0, 6, 2, 8}, pts, 8, 8, &scratch);
  EXPECT_EQ(r.count, 0);
  EXPECT_FALSE(r.from_box);
}

// The far column of the demo: the predicted mask covers two returns from behind the
// target and none of its own. The mask region reports the background; the box, the target.
TEST(MaskDecoder, BoxRegionKeepsATargetItsMaskMissed) {
  pre::PreprocessConfig c;
  c.input_h = c.input_w = 8;
  const pre::ResizeGeometry g = pre::ComputeGeometry(c, 8, 8);
  std::vector<float> seg(2 * 64, 0);
  for (int x = 0; x < 8; ++x) seg[64 + 0 * 8 + x] = 1;  // the mask: row 0 only
  MaskDecoder masks;
  masks.DecodeUnion(seg.data(), 2, g);
  const std::vector<PreparedSample::ProjectedPoint> pts = {
      {1.5f, 0.5f, 98, 0},
      {2.5f, 0.5f, 99, 0},  // behind, in the mask
      {3.5f, 4.5f, 64, -1},
      {4.5f, 5.5f, 64.5f, -1},
      {5.5f, 3.5f, 65, -1}};  // the target
  EXPECT_FLOAT_EQ(masks.TargetRadarStats({0, 0, 8, 8}, pts).range_m, 98.5f);
  std::vector<RadarReturn> scratch;
  const TargetRadar r = BoxRadarStats({0, 0, 8, 8}, pts, 8, 8, &scratch);
  EXPECT_EQ(r.count, 3);
  EXPECT_FLOAT_EQ(r.range_m, 64.5f);
}

TEST(BoxDecoder, NmsSuppressesOverlapsStably) {
  BoxDecoder d;
  std::vector<Detection> dets = {{{0, 0, 10, 10}, 0.5f},
                                 {{1, 1, 10, 10}, 0.9f},
                                 {{20, 20, 30, 30}, 0.5f},
                                 {{0, 0, 10, 10}, 0.5f}};
  std::vector<int> keep;
  d.Nms(dets, 0.7f, 100, &keep);
  EXPECT_EQ(keep, (std::vector<int>{1, 2}));
  d.Nms(dets, 0.99f, 100, &keep);
  EXPECT_EQ(keep, (std::vector<int>{1, 0, 2}));  // equal scores keep input order
  d.Nms(dets, 0.99f, 1, &keep);
  EXPECT_EQ(keep, (std::vector<int>{1}));
  d.Nms({}, 0.7f, 10, &keep);
  EXPECT_TRUE(keep.empty());
}

// A box mostly inside a larger, about as well scored one is lowered (a part of that
// object); a separate box, a box inside a much weaker one and the outer box are not.
TEST(SuppressNested, LowersPartsOfBetterScoredObjects) {
  const NestedSuppression p{.factor = 0.6f};
  std::vector<Detection> dets = {
      {{0, 0, 100, 40}, 0.50f},    // a ship
      {{10, 5, 30, 25}, 0.80f},    // its cabin: inside, the ship scores 0.5 >= 0.5 x 0.8
      {{200, 0, 210, 10}, 0.40f},  // elsewhere
      {{300, 0, 400, 40}, 0.10f},  // a weak large box ...
      {{310, 5, 330, 25}, 0.30f},  // ... around this one: 0.1 < 0.5 x 0.3, kept as it is
      {{90, 30, 110, 50}, 0.45f},  // a quarter inside the ship: kept
  };
  SuppressNested(p, 0.01f, &dets);
  ASSERT_EQ(dets.size(), 6u);
  EXPECT_FLOAT_EQ(dets[0].score, 0.50f);
  EXPECT_FLOAT_EQ(dets[1].score, 0.80f * 0.6f);  // 0.48: now second
  EXPECT_EQ(dets[1].box, (std::array<float, 4>{10, 5, 30, 25}));
  EXPECT_FLOAT_EQ(dets[2].score, 0.45f);
  EXPECT_FLOAT_EQ(dets[3].score, 0.40f);
  EXPECT_FLOAT_EQ(dets[4].score, 0.30f);
  // Cut again at the threshold; factor 1 is off.
  std::vector<Detection> two = {{{0, 0, 100, 40}, 0.50f}, {{10, 5, 30, 25}, 0.20f}};
  SuppressNested(p, 0.15f, &two);
  EXPECT_EQ(two.size(), 1u);
  std::vector<Detection> off = {{{0, 0, 100, 40}, 0.50f}, {{10, 5, 30, 25}, 0.80f}};
  SuppressNested(NestedSuppression{}, 0.01f, &off);
  EXPECT_FLOAT_EQ(off[1].score, 0.80f);  // unchanged, in its place
}

TEST(BoxDecoder, DecodesOneAnchor) {
  // One 1x1 level of stride 8: distances 1, 2, 3, 4 bins via one-hot-ish logits.
  const int reg_max = 16;
  std::vector<float> level(4 * reg_max + 1, -50.0f);
  for (int s = 0; s < 4; ++s) level[s * reg_max + s + 1] = 50.0f;
  level[4 * reg_max] = 3.0f;  // sigmoid 0.9526
  pre::PreprocessConfig c;
  c.input_h = c.input_w = 8;
  BoxDecoder d;
  std::vector<Detection> out;
  const LevelView lv{level.data(), 4 * reg_max + 1, 1, 1};
  d.Decode({&lv, 1}, reg_max, pre::ComputeGeometry(c, 16, 8), {0.5f, 0.7f, 10, {}}, &out);
  ASSERT_EQ(out.size(), 1u);
  // anchor (0.5, 0.5) * 8 = (4, 4); x1 = (0.5 - 1) * 8 = -4 -> clipped 0; y1 = (0.5 - 2) * 8 < 0;
  // x2 = (0.5 + 3) * 8 = 28 -> x 2 = 56 -> clipped to 16; y2 = (0.5 + 4) * 8 = 36 -> 8.
  EXPECT_FLOAT_EQ(out[0].box[0], 0);
  EXPECT_FLOAT_EQ(out[0].box[2], 16);
  EXPECT_FLOAT_EQ(out[0].box[3], 8);
  EXPECT_NEAR(out[0].score, 1 / (1 + std::exp(-3.0)), 1e-6);
  d.Decode({&lv, 1}, reg_max, pre::ComputeGeometry(c, 16, 8), {0.96f, 0.7f, 10, {}}, &out);
  EXPECT_TRUE(out.empty());
}

TEST(BoxDecoder, BoxesWithoutAPixelOfTheFrameAreNoAnswer) {
  // A 4x1 level of stride 8 on a 32x8 input holding a letterboxed 8x2 frame (rows 15-16):
  // the top anchor (4, 4) boxes rows 0-8 of the grey bar, which clip to nothing.
  const int reg_max = 16, c = 4 * reg_max + 1;
  std::vector<float> level(size_t{c} * 4, -50.0f);
  const auto at = [&](int channel) -> float& { return level[size_t(channel) * 4 + 0]; };
  at(0 * reg_max + 1) = 50.0f;  // left 1 cell
  at(2 * reg_max + 1) = 50.0f;  // right 1 cell
  for (int side : {1, 3}) at(side * reg_max) = at(side * reg_max + 1) = 50.0f;  // 0.5 cell
  at(4 * reg_max) = 3.0f;
  pre::ResizeGeometry g;
  g.orig_w = 8, g.orig_h = 2, g.input_w = 8, g.input_h = 32, g.content_w = 8, g.content_h = 2;
  g.pad_y = 15;
  BoxDecoder d;
  std::vector<Detection> out;
  const LevelView lv{level.data(), c, 4, 1};
  d.Decode({&lv, 1}, reg_max, g, {0.5f, 0.7f, 10, {}}, &out);
  EXPECT_TRUE(out.empty());
  g.pad_y = 0, g.orig_h = 32, g.content_h = 32;  // the same box without the bar: an answer
  d.Decode({&lv, 1}, reg_max, g, {0.5f, 0.7f, 10, {}}, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FLOAT_EQ(out[0].box[1], 0);
  EXPECT_FLOAT_EQ(out[0].box[3], 8);
}

RadarCluster ClusterOf(std::vector<float> ranges, std::vector<float> velocities = {}) {
  std::vector<RadarReturn> r;
  for (size_t i = 0; i < ranges.size(); ++i) {
    r.push_back({ranges[i], i < velocities.size() ? velocities[i] : 0.0f});
  }
  return NearestRadarCluster(&r);
}

TEST(NearestRadarCluster, TargetInFrontOfTheShore) {
  // A buoy at 9 m seen against shore returns at 44-60 m: the median of all would be 45.
  const RadarCluster c = ClusterOf({55, 8.8f, 44, 9.1f, 45, 9.0f, 46, 50, 60});
  EXPECT_EQ(c.count, 3);
  EXPECT_FLOAT_EQ(c.range_m, 9.0f);
}

TEST(NearestRadarCluster, MediansAreNumpys) {
  const RadarCluster c = ClusterOf({11.2f, 10, 11, 10.5f}, {4, 1, 3, 2});
  EXPECT_EQ(c.count, 4);
  EXPECT_FLOAT_EQ(c.range_m, 10.75f);  // (10.5 + 11) / 2
  EXPECT_FLOAT_EQ(c.velocity_mps, 2.5f);
}

TEST(NearestRadarCluster, LoneReturnsAreSkippedUnlessNothingAgrees) {
  EXPECT_FLOAT_EQ(ClusterOf({3, 20, 20.4f, 20.8f}).range_m, 20.4f);  // clutter at 3 m
  const RadarCluster alone = ClusterOf({40, 5, 20});
  EXPECT_EQ(alone.count, 1);
  EXPECT_FLOAT_EQ(alone.range_m, 5);
  EXPECT_EQ(ClusterOf({}).count, 0);
}

TEST(NearestRadarCluster, GapGrowsWithRange) {
  // 1.6 m apart splits at 10 m (gap max(1.5, 0.5)); 4 m apart joins at 100 m (gap 5).
  EXPECT_FLOAT_EQ(ClusterOf({10, 11.6f, 20, 20.5f}).range_m, 20.25f);
  EXPECT_FLOAT_EQ(ClusterOf({100, 104, 150, 151}).range_m, 102);
}

}  // namespace
}  // namespace potamoi::engine::post
