// Small in-memory annotations for the data tests.
#pragma once

#include <string>
#include <vector>

#include "data/rle.h"
#include "data/sample.h"

namespace potamoi::data::testing {

// A 6x8 rectangle mask with rows [y1, y2) and columns [x1, x2) set.
inline RleMask RectMask(int h, int w, int x1, int y1, int x2, int y2) {
  std::vector<uint8_t> m(h * w, 0);
  for (int y = y1; y < y2; ++y) {
    for (int x = x1; x < x2; ++x) m[y * w + x] = 1;
  }
  return EncodeMask(m.data(), h, w);
}

// Two targets, two scene objects and a query; image 6x8.
inline Annotation MakeAnnotation(const std::string& id = "000042_1",
                                 const std::string& frame = "000042") {
  Annotation a;
  a.id = id;
  a.frame = frame;
  a.split = Split::kVal;
  a.prompt = "the red boat approaching us within 30 meters — \"quoted\"";
  a.sentence_pattern = SentencePattern::kQuestion;
  a.query_type = QueryType::kPartialFeatures;
  a.waterway = Waterway::kCanal;
  a.lighting = Lighting::kDusk;
  a.image_height = 6;
  a.image_width = 8;
  Target t1;
  t1.instance = 3;
  t1.category = Category::kBoat;
  t1.mask = RectMask(6, 8, 1, 1, 3, 4);
  t1.box = BoundingBox(t1.mask);
  Target t2;
  t2.instance = 5;
  t2.category = Category::kPleasureBoat;
  t2.mask = RectMask(6, 8, 2, 3, 8, 6);
  t2.box = BoundingBox(t2.mask);
  a.targets = {t1, t2};
  a.mask = Union({t1.mask, t2.mask});
  SceneObject o;
  o.instance = 3;
  o.category = Category::kBoat;
  o.color = "red";
  o.size = SizeClass::kSmall;
  o.distance_m = 21.3f;
  o.bearing_deg = -4.1f;
  o.radial_velocity_mps = -1.1f;
  o.speed_mps = 2.2f;
  o.motion = Motion::kApproaching;
  o.image_region = ImageRegion::kLeft;
  o.box = t1.box;
  o.visible = true;
  SceneObject hidden = o;
  hidden.instance = 9;
  hidden.category = Category::kBuoy;
  hidden.color = "yellow";
  hidden.visible = false;
  hidden.motion = Motion::kStationary;
  a.objects = {o, hidden};
  Query q;
  q.category = Category::kBoat;
  q.color = "red";
  q.max_distance_m = 30;
  q.motion = Motion::kApproaching;
  q.superlative = Superlative::kNearest;
  q.count = 2;
  a.query = q;
  return a;
}

}  // namespace potamoi::data::testing
