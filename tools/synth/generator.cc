#include "tools/synth/generator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "data/rle.h"
#include "tools/synth/camera_model.h"
#include "tools/synth/object_model.h"
#include "tools/synth/prompt_grammar.h"
#include "tools/synth/query_eval.h"
#include "tools/synth/radar_sim.h"
#include "tools/synth/rng.h"
#include "tools/synth/scene_layout.h"
#include "tools/synth/scene_render.h"

namespace potamoi::synth {
namespace {

using data::Category;

constexpr int kPlanAttempts = 24;  // layouts tried before falling back to a category query
constexpr int kLayoutsPerPlan = 4;
constexpr int kMinVisiblePixels = 6;
constexpr double kMinVisibleFraction = 0.2;
constexpr double kFirstTimestamp = 1664236800.0;  // 2022-09-27, WaterScenes' first day

float Round2(double v) { return static_cast<float>(std::round(v * 100.0) / 100.0); }

// Scene objects as annotated, with visibility and boxes from the instance map.
std::vector<data::SceneObject> Describe(const std::vector<ObjectSpec>& objects,
                                        const std::vector<RasterStats>& stats,
                                        const cv::Mat& instance_map) {
  const int n = static_cast<int>(objects.size());
  std::vector<std::array<int, 4>> box(n + 1, {INT32_MAX, INT32_MAX, -1, -1});
  for (int y = 0; y < instance_map.rows; ++y) {
    const uint16_t* row = instance_map.ptr<uint16_t>(y);
    for (int x = 0; x < instance_map.cols; ++x) {
      const int id = row[x];
      if (id == 0 || id > n) continue;
      std::array<int, 4>& b = box[id];
      b[0] = std::min(b[0], x), b[1] = std::min(b[1], y);
      b[2] = std::max(b[2], x), b[3] = std::max(b[3], y);
    }
  }
  const float w = static_cast<float>(instance_map.cols);
  std::vector<data::SceneObject> out;
  out.reserve(n);
  for (int i = 0; i < n; ++i) {
    const ObjectSpec& o = objects[i];
    data::SceneObject s;
    s.instance = o.instance;
    s.category = o.category;
    s.color = o.color;
    s.size = o.size;
    s.distance_m = Round2(o.distance_m());
    s.bearing_deg = Round2(o.bearing_deg());
    s.radial_velocity_mps = Round2(o.radial_velocity_mps());
    s.speed_mps = Round2(o.speed_mps);
    s.motion = ClassifyMotion(o.speed_mps, o.radial_velocity_mps());
    s.visible = stats[i].visible_area >= kMinVisiblePixels &&
                stats[i].visible_area >= kMinVisibleFraction * stats[i].full_area;
    const std::array<int, 4>& b = box[o.instance];
    float center = 0;
    if (s.visible && b[2] >= 0) {
      s.box = {static_cast<float>(b[0]), static_cast<float>(b[1]), static_cast<float>(b[2] + 1),
               static_cast<float>(b[3] + 1)};
      center = (s.box[0] + s.box[2]) * 0.5f;
    } else {
      s.box = {0, 0, 0, 0};
      center = w * 0.5f *
               (1.0f + static_cast<float>(std::tan(o.bearing_deg() * M_PI / 180) /
                                          std::tan(kCameraHfovDeg * M_PI / 360)));
    }
    s.image_region = center < w / 3        ? data::ImageRegion::kLeft
                     : center >= 2 * w / 3 ? data::ImageRegion::kRight
                                           : data::ImageRegion::kCenter;
    out.push_back(std::move(s));
  }
  return out;
}

struct Layout {
  QueryPlan plan;
  std::vector<ObjectSpec> objects;
  std::vector<data::SceneObject> described;
  std::vector<int> targets;
  cv::Mat instance_map;
};

bool TryLayout(const QueryPlan& plan, const Scenery& scenery, const CameraModel& cam, Rng& rng,
               bool exact, Layout* out) {
  std::vector<int> intended;
  if (!PlaceObjects(plan, scenery, rng, &out->objects, &intended)) return false;
  const std::vector<RasterStats> stats =
      RasterizeObjects(out->objects, scenery, cam, nullptr, &out->instance_map);
  out->described = Describe(out->objects, stats, out->instance_map);
  out->targets = EvaluateQuery(plan.query, out->described);
  if (out->targets.empty() || static_cast<int>(out->targets.size()) > 15) return false;
  std::sort(intended.begin(), intended.end());
  if (exact && out->targets != intended) return false;
  if (plan.query.count > 0 && static_cast<int>(out->targets.size()) != plan.query.count) {
    return false;
  }
  if (exact && plan.radar_only && !IsRadarOnly(plan.query, out->described)) return false;
  out->plan = plan;
  return true;
}

Layout ChooseLayout(const SynthOptions& opt, uint64_t index, const Scenery& scenery,
                    const CameraModel& cam) {
  Layout layout;
  for (int attempt = 0; attempt < kPlanAttempts; ++attempt) {
    Rng plan_rng = Rng::ForSample(opt.seed, index, Stream::kQuery, attempt / kLayoutsPerPlan);
    const QueryPlan plan = SampleQueryPlan(scenery.waterway, opt.radar_only_p, plan_rng);
    Rng rng = Rng::ForSample(opt.seed, index, Stream::kLayout, attempt);
    if (TryLayout(plan, scenery, cam, rng, /*exact=*/true, &layout)) return layout;
  }
  // Fallback: a category-only query on a single common object always works eventually.
  for (int attempt = 0;; ++attempt) {
    QueryPlan plan;
    plan.type = data::QueryType::kCategory;
    plan.query.category = attempt % 2 ? Category::kBuoy : Category::kBoat;
    plan.num_targets = 1;
    Rng rng = Rng::ForSample(opt.seed, index, Stream::kLayout, 1000 + attempt);
    if (TryLayout(plan, scenery, cam, rng, /*exact=*/attempt < 50, &layout)) return layout;
  }
}

data::RleMask MaskOf(const cv::Mat& instance_map, const std::vector<int>& ids) {
  cv::Mat mask(instance_map.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < instance_map.rows; ++y) {
    const uint16_t* in = instance_map.ptr<uint16_t>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < instance_map.cols; ++x) {
      if (in[x] == 0) continue;
      for (int id : ids) {
        if (in[x] == id) {
          m[x] = 1;
          break;
        }
      }
    }
  }
  return data::EncodeMask(mask.data, mask.rows, mask.cols);
}

}  // namespace

std::string FrameId(uint64_t sample_index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06llu", static_cast<unsigned long long>(sample_index));
  return buf;
}

std::array<int, 3> SplitCounts(int n) {
  const int val = static_cast<int>(std::lround(n * 578.0 / 11568.0));
  const int test = static_cast<int>(std::lround(n * 1736.0 / 11568.0));
  return {n - val - test, val, test};
}

std::vector<data::Split> AssignSplits(uint64_t seed, int n) {
  std::vector<std::pair<uint64_t, int>> keys(n);
  for (int i = 0; i < n; ++i)
    keys[i] = {Rng::SampleSeed(seed, static_cast<uint64_t>(i), Stream::kSplit), i};
  std::sort(keys.begin(), keys.end());
  const std::array<int, 3> counts = SplitCounts(n);
  std::vector<data::Split> out(n, data::Split::kTrain);
  for (int r = 0; r < n; ++r) {
    if (r < counts[1])
      out[keys[r].second] = data::Split::kVal;
    else if (r < counts[1] + counts[2])
      out[keys[r].second] = data::Split::kTest;
  }
  return out;
}

data::Split SplitFor(uint64_t seed, int n, uint64_t index) {
  if (index >= static_cast<uint64_t>(std::max(n, 0))) return data::Split::kTrain;
  const std::pair<uint64_t, uint64_t> mine = {Rng::SampleSeed(seed, index, Stream::kSplit), index};
  int rank = 0;
  for (int i = 0; i < n; ++i) {
    const std::pair<uint64_t, uint64_t> k = {
        Rng::SampleSeed(seed, static_cast<uint64_t>(i), Stream::kSplit), static_cast<uint64_t>(i)};
    rank += k < mine;
  }
  const std::array<int, 3> counts = SplitCounts(n);
  if (rank < counts[1]) return data::Split::kVal;
  if (rank < counts[1] + counts[2]) return data::Split::kTest;
  return data::Split::kTrain;
}

Scene GenerateScene(const SynthOptions& opt, uint64_t index) {
  const CameraModel cam = CameraModel::ForImage(opt.width, opt.height);
  Rng scene_rng = Rng::ForSample(opt.seed, index, Stream::kScene);
  const auto waterway = static_cast<data::Waterway>(scene_rng.Weighted({0.35, 0.35, 0.15, 0.15}));
  const auto lighting = static_cast<data::Lighting>(scene_rng.Weighted({0.55, 0.15, 0.15, 0.15}));
  const Scenery scenery = SampleScenery(waterway, lighting, cam, scene_rng);
  const uint64_t noise_seed = Rng::SampleSeed(opt.seed, index, Stream::kRender);

  Layout layout = ChooseLayout(opt, index, scenery, cam);

  Scene scene;
  scene.frame_id = FrameId(index);
  scene.image = RenderBackground(scenery, cam, noise_seed);
  RasterizeObjects(layout.objects, scenery, cam, &scene.image, &scene.instance_map);
  AddSensorNoise(scenery, noise_seed, &scene.image);
  scene.calibration = cam.ToCalibration();

  std::vector<bool> visible;
  for (const data::SceneObject& o : layout.described) visible.push_back(o.visible);
  Rng radar_rng = Rng::ForSample(opt.seed, index, Stream::kRadar);
  const double timestamp = kFirstTimestamp + static_cast<double>(index) * 0.2;
  scene.radar = SimulateRadar(layout.objects, visible, scene.instance_map, scenery, cam, timestamp,
                              radar_rng);

  data::Annotation& a = scene.annotation;
  a.id = scene.frame_id + "_0";
  a.frame = scene.frame_id;
  a.split = SplitFor(opt.seed, opt.num_samples, index);
  Rng prompt_rng = Rng::ForSample(opt.seed, index, Stream::kPrompt);
  a.sentence_pattern =
      static_cast<data::SentencePattern>(prompt_rng.Weighted({0.35, 0.3, 0.2, 0.15}));
  a.prompt = RenderPrompt(layout.plan.query, a.sentence_pattern,
                          static_cast<int>(layout.targets.size()), prompt_rng);
  a.query_type = layout.plan.type;
  a.waterway = waterway;
  a.lighting = lighting;
  a.image_height = opt.height;
  a.image_width = opt.width;
  for (int id : layout.targets) {
    const data::SceneObject& o = layout.described[static_cast<size_t>(id - 1)];
    data::Target t;
    t.instance = id;
    t.category = o.category;
    t.box = o.box;
    t.mask = MaskOf(scene.instance_map, {id});
    a.targets.push_back(std::move(t));
  }
  a.mask = MaskOf(scene.instance_map, layout.targets);
  a.objects = layout.described;
  a.query = layout.plan.query;
  scene.radar_only = IsRadarOnly(layout.plan.query, layout.described);
  return scene;
}

}  // namespace potamoi::synth
