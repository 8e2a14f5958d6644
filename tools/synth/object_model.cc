#include "tools/synth/object_model.h"

#include <algorithm>
#include <cmath>

namespace potamoi::synth {
namespace {

using data::Category;

// Object-frame point (a forward, b starboard, c up) to world.
struct Frame {
  cv::Point3d origin, fwd, right;
  cv::Point3d operator()(double a, double b, double c) const {
    return origin + fwd * a + right * b + cv::Point3d(0, -c, 0);
  }
};

Frame FrameOf(const ObjectSpec& o) {
  const double s = std::sin(o.heading_rad), c = std::cos(o.heading_rad);
  return {o.position, {s, 0, c}, {c, 0, -s}};
}

// Axis-aligned box in the object frame: a in [a0, a1], b in [-hw, hw], c in [c0, c1].
Part Box(const Frame& f, double a0, double a1, double hw, double c0, double c1, PartTone tone,
         double b_center = 0) {
  Part p;
  p.tone = tone;
  for (double a : {a0, a1})
    for (double b : {b_center - hw, b_center + hw})
      for (double c : {c0, c1}) p.vertices.push_back(f(a, b, c));
  return p;
}

// Vertical prism with a regular n-gon section, tapering from radius r0 at c0 to r1 at c1.
Part Cylinder(const Frame& f, double r0, double r1, double c0, double c1, PartTone tone,
              double a_center = 0, int n = 10) {
  Part p;
  p.tone = tone;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * M_PI * i / n;
    p.vertices.push_back(f(a_center + r0 * std::cos(t), r0 * std::sin(t), c0));
    p.vertices.push_back(f(a_center + r1 * std::cos(t), r1 * std::sin(t), c1));
  }
  return p;
}

// Boat hull: flat stern, straight sides, pointed bow; waterline slightly inset.
Part Hull(const Frame& f, double len, double wid, double deck, double bow_frac, bool pointed_stern,
          PartTone tone) {
  Part p;
  p.tone = tone;
  const double hl = len / 2, hw = wid / 2, bow = len * bow_frac;
  for (double c : {0.0, deck}) {
    const double s = c == 0 ? 0.88 : 1.0;
    if (pointed_stern) {
      p.vertices.push_back(f(-hl * s, 0, c));
      p.vertices.push_back(f((-hl + bow) * s, hw * s, c));
      p.vertices.push_back(f((-hl + bow) * s, -hw * s, c));
    } else {
      p.vertices.push_back(f(-hl * s, hw * s * 0.9, c));
      p.vertices.push_back(f(-hl * s, -hw * s * 0.9, c));
    }
    p.vertices.push_back(f((hl - bow) * s, hw * s, c));
    p.vertices.push_back(f((hl - bow) * s, -hw * s, c));
    p.vertices.push_back(f(hl * s, 0, c));
  }
  return p;
}

// Planar patch on the side of a box facing `eye` (windows); b = +-half_width.
Part SidePatch(const Frame& f, const cv::Point3d& eye, double a0, double a1, double half_width,
               double c0, double c1) {
  const cv::Point3d to_eye = eye - f.origin;
  const double side = to_eye.dot(f.right) >= 0 ? 1.0 : -1.0;
  const double b = side * (half_width + 0.02);
  Part p;
  p.tone = PartTone::kWindow;
  p.radar_reflective = false;
  p.vertices = {f(a0, b, c0), f(a1, b, c0), f(a1, b, c1), f(a0, b, c1)};
  return p;
}

void Windows(const Frame& f, double a0, double a1, double half_width, double c0, double c1,
             double pitch, std::vector<Part>* parts) {
  const cv::Point3d eye(0, 0, 0);
  for (double a = a0 + pitch * 0.2; a + pitch * 0.6 <= a1; a += pitch)
    parts->push_back(SidePatch(f, eye, a, a + pitch * 0.6, half_width, c0, c1));
}

}  // namespace

const CategoryInfo& InfoFor(Category category) {
  static const CategoryInfo kInfo[data::kNumCategories] = {
      // pier: bridge piers and columns, static
      {1.0, 3.0, 4, 150, 0, 0, {"grey", "white", "brown", "red"}, 40, 28},
      // buoy: yellow cylinders with cage tops, static
      {0.5, 1.5, 3, 100, 0, 0, {"yellow", "red", "green", "orange"}, 10, 20},
      // sailor: length = body height; placed with the carrier
      {1.5,
       1.9,
       3,
       80,
       0.5,
       5,
       {"red", "blue", "orange", "yellow", "white", "black", "green"},
       3,
       8},
      // ship: long low barges
      {40, 60, 25, 150, 1.5, 5, {"black", "grey", "brown", "red", "blue"}, 60, 32},
      // boat: small open boats and motorboats
      {4, 8, 4, 150, 0.6, 5, {"red", "white", "blue", "green", "yellow", "orange", "grey"}, 15, 20},
      // pleasure_boat: passenger tour boats with cabin windows
      {10, 30, 10, 150, 0.8, 3.3, {"white", "blue", "red", "yellow", "green"}, 30, 26},
      // kayak
      {3.0, 4.5, 3, 80, 0.5, 2.0, {"red", "yellow", "orange", "green", "blue"}, 4, 10},
      // rubbish: bottles and cartons
      {0.1, 0.5, 3, 35, 0, 0, {"white", "blue", "green", "brown"}, 0.8, 5},
  };
  return kInfo[static_cast<int>(category)];
}

bool CanMove(Category category) { return InfoFor(category).speed_hi_mps > 0; }

cv::Point3d ObjectSpec::velocity() const {
  return {speed_mps * std::sin(heading_rad), 0, speed_mps * std::cos(heading_rad)};
}

double ObjectSpec::distance_m() const { return std::hypot(position.x, position.z); }

double ObjectSpec::bearing_deg() const { return std::atan2(position.x, position.z) * 180.0 / M_PI; }

double ObjectSpec::radial_velocity_mps() const {
  const double d = distance_m();
  if (d < 1e-9) return 0;
  const cv::Point3d v = velocity();
  return (v.x * position.x + v.z * position.z) / d;
}

data::Motion ClassifyMotion(double speed_mps, double radial_mps) {
  if (speed_mps < 0.3) return data::Motion::kStationary;
  if (radial_mps < -0.5 * speed_mps) return data::Motion::kApproaching;
  if (radial_mps > 0.5 * speed_mps) return data::Motion::kMovingAway;
  return data::Motion::kCrossing;
}

data::SizeClass SizeClassFor(Category category, double length_m) {
  const CategoryInfo& info = InfoFor(category);
  const double t = (length_m - info.length_lo_m) / (info.length_hi_m - info.length_lo_m);
  if (t < 1.0 / 3) return data::SizeClass::kSmall;
  if (t < 2.0 / 3) return data::SizeClass::kMedium;
  return data::SizeClass::kLarge;
}

double LengthForSize(Category category, data::SizeClass size, double unit_random) {
  const CategoryInfo& info = InfoFor(category);
  // Stay 5% of a third away from the class edges so the class is unambiguous.
  const double t = (static_cast<int>(size) + 0.05 + 0.9 * unit_random) / 3.0;
  return info.length_lo_m + t * (info.length_hi_m - info.length_lo_m);
}

double DeckHeight(const ObjectSpec& craft) {
  switch (craft.category) {
    case Category::kBoat:
      return std::clamp(0.11 * craft.length_m, 0.45, 0.85);
    case Category::kKayak:
      return 0.25;
    case Category::kPleasureBoat:
      return 1.0;
    case Category::kShip:
      return std::clamp(0.03 * craft.length_m, 1.2, 1.8);
    default:
      return 0;
  }
}

void DeriveDimensions(ObjectSpec* o, double r1, double r2) {
  const double len = o->length_m;
  switch (o->category) {
    case Category::kPier:
      o->width_m = o->variant == 0 ? len : len * (0.6 + 0.4 * r1);
      o->height_m = 3.0 + 5.0 * r2;
      break;
    case Category::kBuoy:
      o->width_m = len;
      o->height_m = len * (1.6 + 0.6 * r1);
      break;
    case Category::kSailor:
      o->width_m = 0.45;
      o->height_m = len;
      break;
    case Category::kShip:
      o->width_m = 8.0 + 3.0 * r1;
      o->height_m = DeckHeight(*o) + 4.0 + r2;
      break;
    case Category::kBoat:
      o->width_m = len * (0.32 + 0.06 * r1);
      o->height_m = DeckHeight(*o) + (o->variant == 1 ? 0.7 : o->variant == 2 ? 2.5 + r2 : 0.35);
      break;
    case Category::kPleasureBoat:
      o->width_m = std::clamp(len * (0.2 + 0.05 * r1), 3.0, 6.5);
      o->height_m = DeckHeight(*o) + 2.3 + (o->variant == 1 ? 2.0 : 0.0);
      break;
    case Category::kKayak:
      o->width_m = 0.6 + 0.2 * r1;
      o->height_m = 0.25;
      break;
    case Category::kRubbish:
      o->width_m = len * (o->variant == 0 ? 0.3 : 0.7);
      o->height_m = len * (o->variant == 0 ? 0.25 : 0.45);
      break;
  }
}

std::vector<Part> BuildParts(const ObjectSpec& o, const ObjectSpec* carrier) {
  std::vector<Part> parts;
  const Frame f = FrameOf(o);
  const double len = o.length_m, wid = o.width_m;
  const double deck = DeckHeight(o);
  switch (o.category) {
    case Category::kPier:
      if (o.variant == 0) {
        parts.push_back(Cylinder(f, len / 2, len / 2, 0, o.height_m, PartTone::kBase));
      } else {
        parts.push_back(Box(f, -len / 2, len / 2, wid / 2, 0, o.height_m, PartTone::kBase));
      }
      parts.push_back(Box(f, -len * 0.65, len * 0.65, wid * 0.65, o.height_m - 0.4, o.height_m,
                          PartTone::kLight));
      parts.push_back(Box(f, -len / 2 - 0.01, len / 2 + 0.01, wid / 2 + 0.01, 0, 0.35,
                          PartTone::kDark));  // wet waterline band
      break;
    case Category::kBuoy:
      if (o.variant == 0) {
        parts.push_back(Cylinder(f, len / 2, len / 2, 0, o.height_m * 0.45, PartTone::kBase));
        // Cage top: a tapering frame, drawn as a solid frustum in the darker tone.
        parts.push_back(Cylinder(f, len * 0.3, len * 0.12, o.height_m * 0.45, o.height_m * 0.95,
                                 PartTone::kDark));
        parts.push_back(Cylinder(f, len * 0.1, len * 0.1, o.height_m * 0.95, o.height_m,
                                 PartTone::kAccent, 0, 6));
      } else {
        parts.push_back(Cylinder(f, len / 2, len * 0.3, 0, o.height_m * 0.7, PartTone::kBase));
        parts.push_back(Cylinder(f, len * 0.05, len * 0.05, o.height_m * 0.7, o.height_m,
                                 PartTone::kMetal, 0, 4));
      }
      break;
    case Category::kBoat:
      parts.push_back(Hull(f, len, wid, deck, 0.25, false, PartTone::kBase));
      parts.push_back(Box(f, -len / 2, len / 2 - len * 0.25, wid / 2 + 0.01, deck - 0.12, deck,
                          PartTone::kLight));  // gunwale stripe
      if (o.variant == 1) {                    // motorboat: cabin with windscreen
        parts.push_back(
            Box(f, -len * 0.1, len * 0.15, wid * 0.38, deck, deck + 0.7, PartTone::kLight));
        Windows(f, -len * 0.08, len * 0.13, wid * 0.38, deck + 0.35, deck + 0.62, len * 0.23,
                &parts);
      } else if (o.variant == 2) {  // fishing boat: wheelhouse and mast
        parts.push_back(
            Box(f, -len * 0.35, -len * 0.1, wid * 0.35, deck, deck + 1.1, PartTone::kLight));
        parts.push_back(Box(f, len * 0.05, len * 0.08, 0.04, deck, o.height_m, PartTone::kMetal));
      }
      parts.push_back(Box(f, -len / 2 - 0.35, -len / 2, 0.15, 0.1, deck + 0.35, PartTone::kDark));
      break;
    case Category::kPleasureBoat: {
      // The camera sits below the cabin roofs, so stacked parts are drawn top down: each
      // lower box then covers the underside of the one above it.
      parts.push_back(Hull(f, len, wid, deck, 0.15, false, PartTone::kBase));
      const double c_top = o.height_m - (o.variant == 1 ? 2.0 : 0.0);
      parts.push_back(Box(f, -len * 0.45, len * 0.33, wid * 0.48, o.height_m - 0.12,
                          o.height_m + 0.05, PartTone::kAccent));  // roof
      if (o.variant == 1) {
        parts.push_back(
            Box(f, -len * 0.35, len * 0.1, wid * 0.42, c_top, o.height_m - 0.12, PartTone::kBase));
        Windows(f, -len * 0.33, len * 0.08, wid * 0.42, c_top + 0.5, o.height_m - 0.4, 1.6, &parts);
      }
      parts.push_back(Box(f, -len * 0.42, len * 0.3, wid * 0.45, deck,
                          o.variant == 1 ? c_top : o.height_m - 0.12, PartTone::kLight));
      Windows(f, -len * 0.4, len * 0.28, wid * 0.45, deck + 0.6,
              (o.variant == 1 ? c_top : o.height_m) - 0.45, 1.6, &parts);
      break;
    }
    case Category::kShip: {
      parts.push_back(Hull(f, len, wid, deck, 0.08, false, PartTone::kBase));
      parts.push_back(Box(f, -len / 2, len / 2 - len * 0.08, wid / 2 + 0.01, deck - 0.25, deck,
                          PartTone::kAccent));  // sheer stripe
      if (o.variant == 1) {                     // cargo heap (sand, gravel)
        parts.push_back(
            Cylinder(f, wid * 0.4, wid * 0.15, deck, deck + 1.6, PartTone::kDark, len * 0.05, 8));
      }
      const double a0 = -len / 2 + 1.0, a1 = -len / 2 + 7.0;
      parts.push_back(Box(f, a0, a1, wid * 0.35, deck, o.height_m, PartTone::kLight));
      Windows(f, a0, a1, wid * 0.35, o.height_m - 1.1, o.height_m - 0.4, 1.5, &parts);
      break;
    }
    case Category::kKayak:
      parts.push_back(Hull(f, len, wid, deck, 0.3, true, PartTone::kBase));
      break;
    case Category::kSailor: {
      const bool sitting = carrier && carrier->category == Category::kKayak;
      const double base = carrier ? DeckHeight(*carrier) : 0.0;
      const double feet = sitting ? base : 0.15;
      const double body = o.length_m * (sitting ? 0.52 : 1.0);
      const double shoulder = feet + body * 0.82;
      parts.push_back(
          Box(f, -0.15, 0.15, 0.22, std::min(base, shoulder - 0.2), shoulder, PartTone::kBase));
      parts.push_back(Cylinder(f, 0.11, 0.11, shoulder + 0.02, feet + body, PartTone::kSkin, 0, 8));
      break;
    }
    case Category::kRubbish:
      if (o.variant == 0) {  // bottle lying in the water
        parts.push_back(Box(f, -len / 2, len / 2, len * 0.15, 0, len * 0.25, PartTone::kBase));
      } else {  // carton
        parts.push_back(Box(f, -len / 2, len / 2, len * 0.35, 0, len * 0.45, PartTone::kBase));
        parts.push_back(
            Box(f, -len / 2, len / 2, len * 0.351, len * 0.3, len * 0.45, PartTone::kLight));
      }
      break;
  }
  return parts;
}

cv::Scalar ColorBgr(const std::string& name) {
  if (name == "red") return {40, 40, 200};
  if (name == "white") return {232, 232, 228};
  if (name == "blue") return {170, 85, 30};
  if (name == "green") return {60, 140, 40};
  if (name == "yellow") return {30, 205, 235};
  if (name == "orange") return {25, 125, 240};
  if (name == "black") return {38, 36, 34};
  if (name == "grey") return {128, 128, 124};
  if (name == "brown") return {40, 70, 120};
  return {128, 128, 128};
}

}  // namespace potamoi::synth
