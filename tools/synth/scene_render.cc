#include "tools/synth/scene_render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "opencv2/imgproc.hpp"

namespace potamoi::synth {
namespace {

using data::Lighting;
using data::Waterway;

constexpr int kShift = 4;  // fixed-point bits for fillConvexPoly (1/16 px)
constexpr double kScale = 1 << kShift;

cv::Scalar Mix(const cv::Scalar& a, const cv::Scalar& b, double t) { return a * (1 - t) + b * t; }

// Smooth periodic noise table in [-1, 1] (sum of a few random-phase sines), made once per
// call site from a seed; used for wave streaks and reflection jitter.
std::array<float, 4096> NoiseTable(uint64_t seed) {
  std::array<float, 4096> t{};
  Rng rng(seed);
  const int freqs[4] = {3, 7, 17, 41};
  double phase[4], amp[4] = {0.4, 0.3, 0.2, 0.1};
  for (double& p : phase) p = rng.Uniform(0, 2 * M_PI);
  for (int i = 0; i < 4096; ++i) {
    double v = 0;
    for (int k = 0; k < 4; ++k) v += amp[k] * std::sin(2 * M_PI * freqs[k] * i / 4096.0 + phase[k]);
    t[i] = static_cast<float>(v);
  }
  return t;
}

// Projects points and fills their convex hull. Returns false (drawing nothing) when any
// point is behind the camera.
bool FillHull(const std::vector<cv::Point3d>& pts, const CameraModel& cam, cv::Mat* img,
              const cv::Scalar& color, cv::Point offset = {0, 0}) {
  std::vector<cv::Point> px;
  px.reserve(pts.size());
  for (const cv::Point3d& p : pts) {
    cv::Point2d q;
    if (!cam.ProjectWorld(p, &q)) return false;
    // Keep far-off-screen coordinates bounded; OpenCV clips the polygon itself.
    q.x = std::clamp(q.x, -1e5, 1e5);
    q.y = std::clamp(q.y, -1e5, 1e5);
    px.emplace_back(static_cast<int>(std::lround((q.x - offset.x) * kScale)),
                    static_cast<int>(std::lround((q.y - offset.y) * kScale)));
  }
  std::vector<cv::Point> hull;
  cv::convexHull(px, hull);
  if (hull.empty()) return false;
  cv::fillConvexPoly(*img, hull, color, cv::LINE_8, kShift);
  return true;
}

std::vector<cv::Point3d> BoxCorners(const cv::Point3d& lo, const cv::Point3d& hi) {
  std::vector<cv::Point3d> c;
  for (double x : {lo.x, hi.x})
    for (double y : {lo.y, hi.y})
      for (double z : {lo.z, hi.z}) c.emplace_back(x, y, z);
  return c;
}

void SetLighting(Lighting lighting, Rng& rng, Scenery* s) {
  switch (lighting) {
    case Lighting::kDay:
      s->sky_top = {215, 160, 110};
      s->sky_horizon = {238, 222, 205};
      s->water_near = {105, 95, 72};
      s->water_far = {165, 158, 140};
      s->light_gain = rng.Uniform(0.9, 1.1);
      s->noise_amplitude = 3;
      break;
    case Lighting::kDusk:
      s->sky_top = {125, 80, 85};
      s->sky_horizon = {115, 170, 245};
      s->water_near = {70, 60, 62};
      s->water_far = {105, 130, 180};
      s->light_gain = rng.Uniform(0.6, 0.8);
      s->noise_amplitude = 5;
      break;
    case Lighting::kNight:
      s->sky_top = {38, 20, 14};
      s->sky_horizon = {70, 52, 44};
      s->water_near = {28, 24, 20};
      s->water_far = {50, 42, 38};
      s->light_gain = rng.Uniform(0.25, 0.4);
      s->noise_amplitude = 9;
      break;
    case Lighting::kFog:
      s->sky_top = {200, 200, 196};
      s->sky_horizon = {212, 212, 208};
      s->water_near = {150, 150, 145};
      s->water_far = {195, 195, 190};
      s->light_gain = rng.Uniform(0.85, 1.0);
      s->fog_visibility_m = rng.Uniform(45, 140);
      s->noise_amplitude = 4;
      break;
  }
  s->fog_color = s->sky_horizon;
}

cv::Scalar BuildingColor(Rng& rng) {
  static const std::vector<cv::Scalar> kColors = {{200, 205, 210}, {170, 175, 180}, {140, 150, 165},
                                                  {120, 130, 140}, {150, 170, 200}, {90, 100, 120},
                                                  {210, 215, 220}, {100, 110, 150}};
  const cv::Scalar c = rng.Pick(kColors);
  return c * rng.Uniform(0.85, 1.1);
}

cv::Scalar TreeColor(Rng& rng) {
  return cv::Scalar(rng.Uniform(30, 60), rng.Uniform(80, 120), rng.Uniform(45, 75));
}

// Buildings and trees on one side bank, from just ahead of the USV to the far shore.
void AddBankBlocks(double bank_x, double side, double building_p, double max_height, Rng& rng,
                   Scenery* s) {
  const double top = kCameraHeightM - s->bank_height_m;  // y of the bank top
  for (double z = rng.Uniform(2, 10); z < s->far_shore_z - 5; z += rng.Uniform(6, 22)) {
    Block b;
    const double setback = rng.Uniform(1, 8);
    const double x_near = bank_x + side * setback;
    if (rng.Bernoulli(building_p)) {
      b.kind = Block::kBuilding;
      const double depth = rng.Uniform(8, 20), len = rng.Uniform(8, 25);
      const double h = rng.Bernoulli(0.15) ? rng.Uniform(25, max_height) : rng.Uniform(5, 20);
      const double x_far = x_near + side * depth;
      b.lo = {std::min(x_near, x_far), top - h, z};
      b.hi = {std::max(x_near, x_far), top, z + len};
      b.color = BuildingColor(rng);
      b.lit_windows = true;
      z += len;
    } else {
      b.kind = Block::kTree;
      const double r = rng.Uniform(1.5, 4), h = rng.Uniform(5, 12);
      b.lo = {std::min(x_near, x_near + side * 2 * r), top - h, z};
      b.hi = {std::max(x_near, x_near + side * 2 * r), top, z + 2 * r};
      b.color = TreeColor(rng);
    }
    s->blocks.push_back(b);
  }
}

void AddFarShoreBlocks(double building_p, double max_height, Rng& rng, Scenery* s) {
  const double z = s->far_shore_z;
  const double half = z * 1.3;
  const double top = kCameraHeightM - s->bank_height_m;
  for (double x = -half; x < half; x += rng.Uniform(6, 30)) {
    Block b;
    const double w = rng.Uniform(8, 35);
    const double dz = rng.Uniform(0, 60);
    if (rng.Bernoulli(building_p)) {
      b.kind = Block::kBuilding;
      const double h = rng.Bernoulli(0.2) ? rng.Uniform(30, max_height) : rng.Uniform(6, 25);
      b.lo = {x, top - h, z + dz};
      b.hi = {x + w, top, z + dz + 15};
      b.color = BuildingColor(rng);
      b.lit_windows = true;
    } else {
      b.kind = Block::kTree;
      const double h = rng.Uniform(6, 16);
      b.lo = {x, top - h, z + dz};
      b.hi = {x + w * 0.6, top, z + dz + 8};
      b.color = TreeColor(rng);
    }
    s->blocks.push_back(b);
  }
}

// The face of a building that looks at the camera, as a rectangle (a0..a1 along the face,
// y0..y1) plus a function to place a point on it.
void DrawWindows(const Block& b, const Scenery& s, const CameraModel& cam, Rng& rng, cv::Mat* img) {
  const bool night = s.lighting == Lighting::kNight || s.lighting == Lighting::kDusk;
  const double p_on = s.lighting == Lighting::kNight ? 0.35 : 0.15;
  const cv::Scalar lit(90, 200, 250), dark = b.color * 0.55;
  // Face toward the water: side buildings show their x face nearest x = 0, far-shore ones
  // their near z face.
  const bool side = b.hi.z - b.lo.z < 40 && std::abs(b.lo.x) > 1 && b.lo.z < s.far_shore_z;
  const double dy = 3.0, da = 3.5;
  for (double y = b.lo.y + 1.0; y + 1.5 < b.hi.y - 1.0; y += dy) {
    const double a_lo = side ? b.lo.z : b.lo.x, a_hi = side ? b.hi.z : b.hi.x;
    for (double a = a_lo + 1.0; a + 1.8 < a_hi; a += da) {
      const bool on = night && rng.Bernoulli(p_on);
      if (!on && night) continue;
      std::vector<cv::Point3d> q;
      if (side) {
        const double x = b.lo.x > 0 ? b.lo.x - 0.05 : b.hi.x + 0.05;
        q = {{x, y, a}, {x, y, a + 1.8}, {x, y + 1.5, a + 1.8}, {x, y + 1.5, a}};
      } else {
        const double z = b.lo.z - 0.05;
        q = {{a, y, z}, {a + 1.8, y, z}, {a + 1.8, y + 1.5, z}, {a, y + 1.5, z}};
      }
      const cv::Scalar c = on ? lit : Shade(s, dark, side ? a : b.lo.z);
      FillHull(q, cam, img, c);
    }
  }
}

void DrawBlock(const Block& b, const Scenery& s, const CameraModel& cam, Rng& rng, cv::Mat* img,
               cv::Mat* water) {
  const double dist = std::max(b.lo.z, 1.0);
  if (b.kind == Block::kTree) {
    // Trunk, then a crown drawn as an ellipse around the projected crown centre.
    const double cxw = (b.lo.x + b.hi.x) / 2, czw = (b.lo.z + b.hi.z) / 2;
    const double r = (b.hi.x - b.lo.x) / 2;
    const double crown_bottom = b.hi.y - (b.hi.y - b.lo.y) * 0.35;
    FillHull(BoxCorners({cxw - 0.2, crown_bottom, czw - 0.2}, {cxw + 0.2, b.hi.y, czw + 0.2}), cam,
             img, Shade(s, {40, 55, 70}, dist));
    FillHull(BoxCorners({cxw - 0.2, crown_bottom, czw - 0.2}, {cxw + 0.2, b.hi.y, czw + 0.2}), cam,
             water, 0);
    cv::Point2d c, e;
    const double cy_w = (b.lo.y + crown_bottom) / 2;
    if (cam.ProjectWorld({cxw, cy_w, czw}, &c) && cam.ProjectWorld({cxw + r, b.lo.y, czw}, &e)) {
      const cv::Size axes(std::max(1, static_cast<int>(std::abs(e.x - c.x))),
                          std::max(1, static_cast<int>(std::abs(e.y - c.y))));
      const cv::Point center(static_cast<int>(c.x), static_cast<int>(c.y));
      cv::ellipse(*img, center, axes, 0, 0, 360, Shade(s, b.color, dist), cv::FILLED);
      cv::ellipse(*water, center, axes, 0, 0, 360, 0, cv::FILLED);
    }
    return;
  }
  const std::vector<cv::Point3d> corners = BoxCorners(b.lo, b.hi);
  FillHull(corners, cam, img, Shade(s, b.color, dist));
  FillHull(corners, cam, water, 0);
  if (b.lit_windows && cam.width() >= 960) DrawWindows(b, s, cam, rng, img);
  if (b.lit_windows && cam.width() < 960 && s.lighting == Lighting::kNight) {
    DrawWindows(b, s, cam, rng, img);
  }
}

// Land, embankment walls and far shore: large planar quads.
void DrawBanks(const Scenery& s, const CameraModel& cam, cv::Mat* img, cv::Mat* water) {
  const double h = kCameraHeightM, top = h - s.bank_height_m, zf = s.far_shore_z;
  const cv::Scalar land = Shade(s, {95, 125, 115}, 60), wall = Shade(s, {120, 135, 145}, 40);
  const cv::Scalar far_wall = Shade(s, {110, 125, 130}, zf);
  // Far shore: a wall across the whole view, and land behind it.
  const double half = zf * 1.5;
  const std::vector<cv::Point3d> fw = {
      {-half, top, zf}, {half, top, zf}, {half, h, zf}, {-half, h, zf}};
  FillHull(fw, cam, img, far_wall);
  FillHull(fw, cam, water, 0);
  if (!s.side_banks) return;
  for (int side : {-1, 1}) {
    const double x = side < 0 ? s.left_bank_x : s.right_bank_x;
    const double z0 = 0.6;
    // Land on top of the bank (visible only when the bank is lower than the camera).
    const std::vector<cv::Point3d> ground = {
        {x, top, z0}, {x, top, zf}, {x + side * 400.0, top, zf}, {x + side * 400.0, top, z0}};
    FillHull(ground, cam, img, land);
    FillHull(ground, cam, water, 0);
    const std::vector<cv::Point3d> face = {{x, top, z0}, {x, top, zf}, {x, h, zf}, {x, h, z0}};
    FillHull(face, cam, img, wall);
    FillHull(face, cam, water, 0);
  }
}

// Water: perspective-scaled wave streaks over a depth-graded base colour, blended with a
// jittered mirror image of the scenery above each column's waterline.
void DrawWater(const Scenery& s, const CameraModel& cam, uint64_t noise_seed, const cv::Mat& water,
               cv::Mat* img) {
  const int w = cam.width(), hgt = cam.height();
  const std::array<float, 4096> waves = NoiseTable(noise_seed);
  const std::array<float, 4096> jitter = NoiseTable(noise_seed ^ 0x5a5a);
  std::vector<int> top(w, hgt);
  for (int u = 0; u < w; ++u) {
    for (int v = static_cast<int>(cam.cy()); v < hgt; ++v) {
      if (water.at<uint8_t>(v, u)) {
        top[u] = v;
        break;
      }
    }
  }
  const cv::Mat above = img->clone();
  const double wave_amp = s.waterway == data::Waterway::kLake ? 14 : 10;
  for (int v = static_cast<int>(std::ceil(cam.cy())); v < hgt; ++v) {
    const double dv = v + 0.5 - cam.cy();
    const double z = cam.fy() * kCameraHeightM / dv;
    const double t_near = std::exp(-z / 40.0);
    const cv::Scalar base = Mix(s.water_far, s.water_near, t_near);
    const double refl = 0.55 - 0.3 * t_near;
    const double fog = 1 - std::exp(-z / s.fog_visibility_m);
    const double amp = wave_amp * (0.4 + 0.6 * t_near);
    const int band = static_cast<int>(z / 0.7);
    const int row_phase = static_cast<int>(SplitMix64(noise_seed + band) & 4095);
    const double px_per_m = cam.fx() / z;
    const double jit_amp = std::min(6.0, 0.25 * px_per_m);
    uint8_t* out = img->ptr<uint8_t>(v);
    const uint8_t* wm = water.ptr<uint8_t>(v);
    for (int u = 0; u < w; ++u) {
      if (!wm[u]) continue;
      const double xm = (u - cam.cx()) / px_per_m;  // metres across at this depth
      const int idx = (static_cast<int>(xm * 40.0) + row_phase) & 4095;
      const double wave = amp * waves[idx];
      const int ru = std::clamp(u + static_cast<int>(jit_amp * jitter[idx]), 0, w - 1);
      const int rv = 2 * top[ru] - v;
      const uint8_t* r = nullptr;
      if (rv >= 0 && rv < top[ru]) r = above.ptr<uint8_t>(rv) + 3 * ru;
      for (int c = 0; c < 3; ++c) {
        const double rc = r ? r[c] : s.sky_horizon[c];
        double val = base[c] * (1 - refl) + rc * refl * 0.85 + wave;
        val = val * (1 - fog) + s.fog_color[c] * fog;
        out[3 * u + c] = cv::saturate_cast<uint8_t>(val);
      }
    }
  }
}

cv::Scalar ToneColor(const ObjectSpec& o, PartTone tone, const Scenery& s) {
  const cv::Scalar base = ColorBgr(o.color);
  const double lum = (base[0] + base[1] + base[2]) / 3;
  switch (tone) {
    case PartTone::kBase:
      return base;
    case PartTone::kDark:
      return base * 0.55;
    case PartTone::kLight:
      if (o.category == data::Category::kPier) return base * 1.15;
      return Mix(base, {225, 225, 222}, 0.7);
    case PartTone::kAccent:
      return lum > 150 ? cv::Scalar(60, 60, 170) : cv::Scalar(215, 215, 210);
    case PartTone::kWindow:
      return s.lighting == Lighting::kNight ? cv::Scalar(90, 200, 250) : cv::Scalar(75, 58, 48);
    case PartTone::kSkin:
      return {120, 155, 205};
    case PartTone::kMetal:
      return {95, 95, 100};
  }
  return base;
}

}  // namespace

Scenery SampleScenery(Waterway waterway, Lighting lighting, const CameraModel& cam, Rng& rng) {
  (void)cam;
  Scenery s;
  s.waterway = waterway;
  s.lighting = lighting;
  SetLighting(lighting, rng, &s);
  s.ego_speed_mps = rng.Bernoulli(0.2) ? 0.0 : rng.Uniform(0.5, 2.5);
  double width = 0, building_p = 0.5, max_height = 60;
  switch (waterway) {
    case Waterway::kCanal:
      width = rng.Uniform(30, 100);
      s.bank_height_m = rng.Uniform(1.0, 2.5);
      s.far_shore_z = rng.Uniform(250, 600);
      building_p = 0.65;
      max_height = 80;
      break;
    case Waterway::kRiver:
      width = rng.Uniform(60, 200);
      s.bank_height_m = rng.Uniform(0.5, 1.5);
      s.far_shore_z = rng.Uniform(400, 1200);
      building_p = 0.35;
      max_height = 90;
      break;
    case Waterway::kLake:
      width = 0;  // one shore along a side, far out; open water on the other
      s.side_banks = true;
      s.bank_height_m = rng.Uniform(0.5, 1.5);
      s.far_shore_z = rng.Uniform(300, 1500);
      building_p = 0.4;
      max_height = 100;
      break;
    case Waterway::kMoat:
      width = rng.Uniform(18, 40);
      s.bank_height_m = rng.Uniform(2.5, 5.0);
      s.far_shore_z = rng.Uniform(150, 300);
      building_p = 0.2;
      max_height = 30;
      break;
  }
  if (waterway == Waterway::kLake) {
    const double shore = rng.Uniform(70, 150);
    const bool left = rng.Bernoulli(0.5);
    s.left_bank_x = left ? -shore : -1e4;
    s.right_bank_x = left ? 1e4 : shore;
    AddBankBlocks(left ? s.left_bank_x : s.right_bank_x, left ? -1 : 1, building_p, max_height, rng,
                  &s);
  } else {
    const double offset = rng.Uniform(-0.25, 0.25) * width;
    s.left_bank_x = -width / 2 + offset;
    s.right_bank_x = width / 2 + offset;
    AddBankBlocks(s.left_bank_x, -1, building_p, max_height, rng, &s);
    AddBankBlocks(s.right_bank_x, +1, building_p, max_height, rng, &s);
  }
  AddFarShoreBlocks(building_p, max_height, rng, &s);
  std::stable_sort(s.blocks.begin(), s.blocks.end(),
                   [](const Block& a, const Block& b) { return a.lo.z > b.lo.z; });
  return s;
}

bool InWater(const Scenery& s, double x, double z, double margin) {
  if (z > s.far_shore_z - margin) return false;
  if (!s.side_banks) return true;
  return x > s.left_bank_x + margin && x < s.right_bank_x - margin;
}

cv::Scalar Shade(const Scenery& s, const cv::Scalar& bgr, double distance_m) {
  const double fog = 1 - std::exp(-distance_m / s.fog_visibility_m);
  return Mix(bgr * s.light_gain, s.fog_color, fog);
}

cv::Mat RenderBackground(const Scenery& s, const CameraModel& cam, uint64_t noise_seed) {
  const int w = cam.width(), h = cam.height();
  cv::Mat img(h, w, CV_8UC3);
  cv::Mat water(h, w, CV_8U, cv::Scalar(0));
  const int horizon = std::clamp(static_cast<int>(std::ceil(cam.cy())), 0, h);
  for (int v = 0; v < horizon; ++v) {
    const double t = std::pow(static_cast<double>(v) / std::max(1, horizon), 0.8);
    img.row(v).setTo(Mix(s.sky_top, s.sky_horizon, t));
  }
  water.rowRange(horizon, h).setTo(1);
  img.rowRange(horizon, h).setTo(s.water_near);
  DrawBanks(s, cam, &img, &water);
  Rng rng(noise_seed ^ 0xb10c);
  for (const Block& b : s.blocks) DrawBlock(b, s, cam, rng, &img, &water);
  DrawWater(s, cam, noise_seed, water, &img);
  return img;
}

std::vector<RasterStats> RasterizeObjects(const std::vector<ObjectSpec>& objects, const Scenery& s,
                                          const CameraModel& cam, cv::Mat* bgr,
                                          cv::Mat* instance_map) {
  const int n = static_cast<int>(objects.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  auto key = [&](int i) {
    const ObjectSpec& o = objects[i];
    return o.carrier >= 0 ? objects[o.carrier].distance_m() : o.distance_m();
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const double ka = key(a), kb = key(b);
    if (ka != kb) return ka > kb;
    const bool sa = objects[a].carrier >= 0, sb = objects[b].carrier >= 0;
    if (sa != sb) return !sa;  // carrier before its sailors
    return objects[a].instance < objects[b].instance;
  });
  std::vector<std::vector<Part>> parts(n);
  for (int i = 0; i < n; ++i) {
    const ObjectSpec& o = objects[i];
    parts[i] = BuildParts(o, o.carrier >= 0 ? &objects[o.carrier] : nullptr);
  }
  *instance_map = cv::Mat(cam.height(), cam.width(), CV_16U, cv::Scalar(0));
  if (bgr) {
    // Reflections: parts mirrored in the water plane, dimmed towards the water colour.
    for (int i : order) {
      const ObjectSpec& o = objects[i];
      const double d = o.distance_m();
      const cv::Scalar water = Mix(s.water_far, s.water_near, std::exp(-d / 40.0));
      for (const Part& p : parts[i]) {
        std::vector<cv::Point3d> m = p.vertices;
        for (cv::Point3d& q : m) q.y = 2 * kCameraHeightM - q.y;
        const cv::Scalar c = Shade(s, Mix(ToneColor(o, p.tone, s), water, 0.55), d);
        FillHull(m, cam, bgr, c);
      }
    }
  }
  std::vector<RasterStats> stats(n);
  std::vector<cv::Rect> rects(n);
  const cv::Rect image_rect(0, 0, cam.width(), cam.height());
  for (int i : order) {
    const ObjectSpec& o = objects[i];
    const double d = o.distance_m();
    // Bounding rectangle of the projection, for the unoccluded area.
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (const Part& p : parts[i]) {
      for (const cv::Point3d& q : p.vertices) {
        cv::Point2d px;
        if (!cam.ProjectWorld(q, &px)) continue;
        x0 = std::min(x0, px.x), y0 = std::min(y0, px.y);
        x1 = std::max(x1, px.x), y1 = std::max(y1, px.y);
      }
    }
    if (x1 < x0) continue;
    const cv::Rect box(cv::Point(static_cast<int>(std::floor(std::max(x0, -1.0))) - 1,
                                 static_cast<int>(std::floor(std::max(y0, -1.0))) - 1),
                       cv::Point(static_cast<int>(std::ceil(std::min(x1, 1e5))) + 2,
                                 static_cast<int>(std::ceil(std::min(y1, 1e5))) + 2));
    rects[i] = box & image_rect;
    cv::Mat alone;
    if (rects[i].area() > 0) alone = cv::Mat(rects[i].size(), CV_8U, cv::Scalar(0));
    for (const Part& p : parts[i]) {
      FillHull(p.vertices, cam, instance_map, o.instance);
      if (bgr) {
        const cv::Scalar c = p.tone == PartTone::kWindow && s.lighting == Lighting::kNight
                                 ? ToneColor(o, p.tone, s)
                                 : Shade(s, ToneColor(o, p.tone, s), d);
        FillHull(p.vertices, cam, bgr, c);
      }
      if (!alone.empty()) FillHull(p.vertices, cam, &alone, 1, rects[i].tl());
    }
    if (!alone.empty()) stats[i].full_area = cv::countNonZero(alone);
  }
  for (int i = 0; i < n; ++i) {
    if (rects[i].area() <= 0) continue;
    const cv::Mat roi = (*instance_map)(rects[i]);
    int count = 0;
    for (int y = 0; y < roi.rows; ++y) {
      const uint16_t* row = roi.ptr<uint16_t>(y);
      for (int x = 0; x < roi.cols; ++x) count += row[x] == objects[i].instance;
    }
    stats[i].visible_area = count;
  }
  return stats;
}

void AddSensorNoise(const Scenery& s, uint64_t noise_seed, cv::Mat* bgr) {
  const int amp = static_cast<int>(s.noise_amplitude);
  if (amp <= 0) return;
  uint64_t state = SplitMix64(noise_seed);
  for (int y = 0; y < bgr->rows; ++y) {
    uint8_t* row = bgr->ptr<uint8_t>(y);
    for (int x = 0; x < bgr->cols * 3; x += 8) {
      state = SplitMix64(state);
      uint64_t bits = state;
      const int end = std::min(x + 8, bgr->cols * 3);
      for (int k = x; k < end; ++k, bits >>= 8) {
        const int noise = static_cast<int>(bits & 0xff) * (2 * amp + 1) / 256 - amp;
        row[k] = cv::saturate_cast<uint8_t>(row[k] + noise);
      }
    }
  }
}

}  // namespace potamoi::synth
