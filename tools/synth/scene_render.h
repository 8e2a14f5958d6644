// Scene rendering: the waterway (sky gradient, far shore with buildings and trees, side
// banks, water with waves and reflections), the lighting (day, dusk, night, fog) and the
// objects, drawn far to near (painter's algorithm) into both the BGR image and an instance
// map, so every instance mask is exactly the set of pixels that show the object.
//
//   Scenery s = SampleScenery(Waterway::kCanal, Lighting::kDay, cam, rng);
//   cv::Mat bgr = RenderBackground(s, cam, noise_seed);
//   RasterizeObjects(objects, s, cam, &bgr, &instance_map);   // instance_map: CV_16U
//
// All functions are thread-safe (no shared mutable state).
#pragma once

#include <cstdint>
#include <vector>

#include "data/sample.h"
#include "opencv2/core/mat.hpp"
#include "tools/synth/camera_model.h"
#include "tools/synth/object_model.h"
#include "tools/synth/rng.h"

namespace potamoi::synth {

// A building, tree or reed bed on a bank or the far shore; a world-frame box.
struct Block {
  enum Kind { kBuilding, kTree, kReeds, kWall } kind = kBuilding;
  cv::Point3d lo, hi;  // min / max corners (note y down: lo.y is the top)
  cv::Scalar color;
  bool lit_windows = false;
};

struct Scenery {
  data::Waterway waterway = data::Waterway::kRiver;
  data::Lighting lighting = data::Lighting::kDay;
  double left_bank_x = -20, right_bank_x = 20;  // water spans x in (left, right)
  bool side_banks = true;      // false: only the far shore (lakes have one far side shore)
  double bank_height_m = 1.5;  // embankment top above the water
  double far_shore_z = 400;    // far shore distance along z
  double ego_speed_mps = 1.0;  // USV speed along +z
  std::vector<Block> blocks;   // sorted far to near
  // Lighting model.
  cv::Scalar sky_top, sky_horizon, water_near, water_far, fog_color;
  double light_gain = 1.0;        // multiplies object and scenery colours
  double fog_visibility_m = 1e9;  // e-folding distance of the fog blend
  double noise_amplitude = 3;     // sensor noise, 8-bit levels
};

Scenery SampleScenery(data::Waterway waterway, data::Lighting lighting, const CameraModel& cam,
                      Rng& rng);

// True when (x, z) on the water is at least `margin` inside the banks and short of the far
// shore.
bool InWater(const Scenery& s, double x, double z, double margin);

// Applies lighting gain and fog for something `distance_m` away.
cv::Scalar Shade(const Scenery& s, const cv::Scalar& bgr, double distance_m);

// Renders the empty scene (CV_8UC3, cam.height() x cam.width()).
cv::Mat RenderBackground(const Scenery& s, const CameraModel& cam, uint64_t noise_seed);

struct RasterStats {
  int full_area = 0;     // pixels the object would cover unoccluded (inside the image)
  int visible_area = 0;  // pixels it covers in the final instance map
};

// Draws objects far to near (sailors right after their carrier) into *bgr (may be null, to
// rasterise only the instance map) and *instance_map (CV_16U, 0 = background, else the
// object's `instance`). Reflections are drawn on the water first when bgr is non-null.
// Returns per-object pixel counts, indexed like `objects`.
std::vector<RasterStats> RasterizeObjects(const std::vector<ObjectSpec>& objects, const Scenery& s,
                                          const CameraModel& cam, cv::Mat* bgr,
                                          cv::Mat* instance_map);

// Adds sensor noise (deterministic in noise_seed), after the objects are drawn.
void AddSensorNoise(const Scenery& s, uint64_t noise_seed, cv::Mat* bgr);

}  // namespace potamoi::synth
