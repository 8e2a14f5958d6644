// Object models of the WaterVG categories (spec §9.4): per-category tables (sizes, colours,
// speeds, radar behaviour) and the 3-D geometry that the renderer projects and the radar
// samples. Every object is a union of convex solids ("parts"), so the silhouette of a part
// is the convex hull of its projected vertices — exact and cheap to rasterise.
//
// Object frame: origin at the waterline centre, a = forward (heading), b = starboard,
// c = up. Parts are built in that frame and stored in world coordinates.
//
// All functions are pure and thread-safe.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "data/sample.h"
#include "opencv2/core/types.hpp"

namespace potamoi::synth {

struct CategoryInfo {
  double length_lo_m, length_hi_m;  // overall length (diameter for round objects)
  double min_distance_m, max_distance_m;
  double speed_lo_mps, speed_hi_mps;  // when moving; 0, 0 = never moves
  std::vector<std::string> colors;
  double radar_points_at_10m;  // expected returns before dropouts
  double power_db_at_10m;      // mean SNR
};

const CategoryInfo& InfoFor(data::Category category);
bool CanMove(data::Category category);

// A generated object: everything needed to draw it, simulate it and describe it.
struct ObjectSpec {
  int instance = 0;  // 1-based within the frame
  data::Category category = data::Category::kBoat;
  std::string color;
  data::SizeClass size = data::SizeClass::kMedium;
  double length_m = 1, width_m = 1, height_m = 1;  // height = top above the water
  int variant = 0;                                 // silhouette variant, category-specific
  cv::Point3d position;                            // waterline centre, world frame
  double heading_rad = 0;                          // 0 = +z (away), +pi/2 = +x (right)
  double speed_mps = 0;
  int carrier = -1;  // sailors: index (in the object list) of the boat or kayak they are in

  cv::Point3d velocity() const;        // world frame, horizontal
  double distance_m() const;           // horizontal, from the camera
  double bearing_deg() const;          // positive to the right
  double radial_velocity_mps() const;  // along the line of sight, negative = approaching
};

// Motion class from speed and radial velocity: stationary below 0.3 m/s; approaching /
// moving away when the radial part is more than half the speed; crossing otherwise.
data::Motion ClassifyMotion(double speed_mps, double radial_mps);

// Size class from the length within the category's range (thirds).
data::SizeClass SizeClassFor(data::Category category, double length_m);
// Samples a length inside the size class's third of the category range.
double LengthForSize(data::Category category, data::SizeClass size, double unit_random);

enum class PartTone { kBase, kDark, kLight, kAccent, kWindow, kSkin, kMetal };

struct Part {
  std::vector<cv::Point3d> vertices;  // world frame; convex solid (or planar convex patch)
  PartTone tone = PartTone::kBase;
  bool radar_reflective = true;  // windows and decals add no separate radar returns
};

// Builds the object's parts in world coordinates, in drawing order (later parts on top).
// Sailors are built from the gunwale of their carrier up (`carrier` may be null).
std::vector<Part> BuildParts(const ObjectSpec& object, const ObjectSpec* carrier);

// Sets width_m, height_m and variant-dependent extents from length_m, category and
// variant; r1, r2 are uniform [0, 1) draws for the free proportions.
void DeriveDimensions(ObjectSpec* object, double r1, double r2);

// Deck (gunwale) height above the water of a boat or kayak; 0 for other categories.
double DeckHeight(const ObjectSpec& craft);

// BGR colour of a named colour.
cv::Scalar ColorBgr(const std::string& name);

}  // namespace potamoi::synth
