#include "tools/synth/scene_layout.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

namespace potamoi::synth {
namespace {

using data::Category;
using data::ImageRegion;
using data::Motion;
using data::QueryType;
using data::SizeClass;
using data::Superlative;

constexpr double kDeg = M_PI / 180.0;
constexpr double kMaxBearingDeg = 46;

// What a placed object must satisfy.
struct Want {
  Category category = Category::kBoat;
  std::optional<std::string> color;
  std::optional<SizeClass> size;
  std::optional<ImageRegion> region;
  std::optional<Motion> motion;
  double d_lo = 0, d_hi = 1e9;
  double s_lo = 0, s_hi = 1e9;
  double b_lo = -kMaxBearingDeg, b_hi = kMaxBearingDeg;
  bool no_sailor = false;
};

double MaxDistance(const Scenery& s, Category c) {
  const double cap = s.waterway == data::Waterway::kMoat ? 80.0 : 150.0;
  return std::min(cap, InfoFor(c).max_distance_m);
}

int SampleTargetCount(QueryType type, Category c, Rng& rng) {
  int n;
  if (type == QueryType::kNumber) {
    n = 2 + rng.Weighted({0.5, 0.25, 0.12, 0.06, 0.04, 0.03});
  } else {
    const std::vector<double> w = type == QueryType::kCategory
                                      ? std::vector<double>{0.38, 0.24, 0.12, 0.08, 0.06, 0.12}
                                      : std::vector<double>{0.62, 0.24, 0.08, 0.03, 0.015, 0.015};
    const int bucket = rng.Weighted(w);
    n = bucket < 5 ? bucket + 1 : rng.UniformInt(6, 15);
  }
  int cap = 15;
  if (c == Category::kShip) cap = 3;
  if (c == Category::kPleasureBoat) cap = 5;
  if (c == Category::kKayak || c == Category::kSailor) cap = 6;
  if (c == Category::kRubbish) cap = 8;
  return std::min(n, cap);
}

float RoundDistance(double d) {
  static const std::vector<double> kSteps = {5,  8,  10, 15, 20, 25,  30,
                                             40, 50, 60, 70, 80, 100, 120};
  double best = kSteps[0];
  for (double s : kSteps)
    if (std::abs(s - d) < std::abs(best - d)) best = s;
  return static_cast<float>(best);
}

Motion RandomMotion(Category c, Rng& rng, bool moving_only) {
  if (!CanMove(c)) return Motion::kStationary;
  const int k = rng.Weighted({0.4, 0.3, moving_only ? 0.0 : 0.15, 0.15});
  return static_cast<Motion>(k);
}

// Adds distance / motion / speed filters to the query, all satisfiable by category c.
void AddDistanceFilter(Category c, data::Waterway w, Rng& rng, data::Query* q) {
  const double lo = InfoFor(c).min_distance_m,
               hi = std::min(InfoFor(c).max_distance_m, w == data::Waterway::kMoat ? 80.0 : 150.0);
  const int kind = rng.Weighted({0.5, 0.35, 0.15});
  if (kind == 0 || kind == 2) {
    q->max_distance_m = RoundDistance(rng.Uniform(lo + 0.3 * (hi - lo), lo + 0.75 * (hi - lo)));
    if (*q->max_distance_m < lo * 1.5 + 3) q->max_distance_m = RoundDistance(lo * 1.5 + 5);
  }
  if (kind == 1 || kind == 2) {
    const double top = q->max_distance_m ? *q->max_distance_m / 1.8 : lo + 0.6 * (hi - lo);
    const float m = RoundDistance(rng.Uniform(lo + 2, std::max(lo + 3, top)));
    if (m * 1.2 + 2 < (q->max_distance_m ? *q->max_distance_m / 1.15 : hi)) q->min_distance_m = m;
  }
}

void AddMotionFilter(Category c, Rng& rng, data::Query* q) {
  if (!CanMove(c)) {
    q->motion = Motion::kStationary;
    return;
  }
  if (rng.Bernoulli(0.2) && InfoFor(c).speed_hi_mps >= 3.0) {
    q->min_speed_mps =
        static_cast<float>(rng.UniformInt(1, static_cast<int>(InfoFor(c).speed_hi_mps) - 2));
    if (rng.Bernoulli(0.5)) q->motion = RandomMotion(c, rng, true);
    return;
  }
  q->motion = RandomMotion(c, rng, false);
}

}  // namespace

QueryPlan SampleQueryPlan(data::Waterway waterway, double radar_only_p, Rng& rng) {
  QueryPlan plan;
  data::Query& q = plan.query;
  plan.type = static_cast<QueryType>(rng.Weighted({0.2, 0.4, 0.15, 0.25}));
  std::vector<double> cw = {0.17, 0.14, 0.08, 0.15, 0.2, 0.12, 0.07, 0.07};
  if (waterway == data::Waterway::kMoat) cw[static_cast<int>(Category::kShip)] = 0;
  const Category c = static_cast<Category>(rng.Weighted(cw));
  q.category = c;
  plan.num_targets = SampleTargetCount(plan.type, c, rng);
  const CategoryInfo& info = InfoFor(c);
  const bool has_size = c != Category::kSailor;
  switch (plan.type) {
    case QueryType::kCategory:
      break;
    case QueryType::kExactFeatures:
      plan.radar_only = rng.Bernoulli(radar_only_p);
      q.color = rng.Pick(info.colors);
      if (has_size) q.size = static_cast<SizeClass>(rng.UniformInt(0, 2));
      q.image_region = static_cast<ImageRegion>(rng.UniformInt(0, 2));
      AddMotionFilter(c, rng, &q);
      if (plan.num_targets == 1 && rng.Bernoulli(0.3)) {
        q.superlative = rng.Bernoulli(0.7) ? Superlative::kNearest : Superlative::kFarthest;
        q.count = 1;
      } else {
        AddDistanceFilter(c, waterway, rng, &q);
      }
      break;
    case QueryType::kPartialFeatures: {
      plan.radar_only = rng.Bernoulli(radar_only_p);
      // Visual attributes: 0-2 of colour, size, region; radar: distance and/or motion.
      const int n_visual = rng.Weighted({0.35, 0.45, 0.2});
      std::vector<int> visual = {0, 1, 2};
      for (int i = 0; i < n_visual; ++i) {
        const int k = rng.UniformInt(i, 2);
        std::swap(visual[i], visual[k]);
        if (visual[i] == 0) q.color = rng.Pick(info.colors);
        if (visual[i] == 1 && has_size) q.size = static_cast<SizeClass>(rng.UniformInt(0, 2));
        if (visual[i] == 2) q.image_region = static_cast<ImageRegion>(rng.UniformInt(0, 2));
      }
      const bool want_radar = plan.radar_only || n_visual == 0 || rng.Bernoulli(0.4);
      if (want_radar) {
        const int kind = CanMove(c) ? rng.Weighted({0.4, 0.45, 0.15}) : 0;
        if (kind == 0 || kind == 2) {
          if (plan.num_targets == 1 && rng.Bernoulli(0.35)) {
            q.superlative = rng.Bernoulli(0.7) ? Superlative::kNearest : Superlative::kFarthest;
            q.count = 1;
          } else {
            AddDistanceFilter(c, waterway, rng, &q);
          }
        }
        if (kind == 1 || kind == 2) AddMotionFilter(c, rng, &q);
      } else if (!q.color && !q.size && !q.image_region) {
        q.color = rng.Pick(info.colors);
      }
      break;
    }
    case QueryType::kNumber:
      plan.radar_only = rng.Bernoulli(radar_only_p);
      q.count = plan.num_targets;
      if (rng.Bernoulli(0.4)) q.color = rng.Pick(info.colors);
      if (plan.radar_only) {
        const bool fast = CanMove(c) && rng.Bernoulli(0.25);
        q.superlative = fast                  ? Superlative::kFastest
                        : rng.Bernoulli(0.75) ? Superlative::kNearest
                                              : Superlative::kFarthest;
      } else {
        const int k = rng.Weighted({0.5, 0.25, 0.25});
        q.superlative = k == 0   ? Superlative::kNone
                        : k == 1 ? Superlative::kLeftmost
                                 : Superlative::kRightmost;
      }
      break;
  }
  return plan;
}

namespace {

double BearingFor(const Want& w, Rng& rng) {
  double lo = w.b_lo, hi = w.b_hi;
  if (w.region == ImageRegion::kLeft) lo = std::max(lo, -kMaxBearingDeg), hi = std::min(hi, -26.0);
  if (w.region == ImageRegion::kCenter) lo = std::max(lo, -16.0), hi = std::min(hi, 16.0);
  if (w.region == ImageRegion::kRight) lo = std::max(lo, 26.0), hi = std::min(hi, kMaxBearingDeg);
  return rng.Uniform(lo, std::max(lo, hi));
}

bool Collides(const ObjectSpec& a, const std::vector<ObjectSpec>& others) {
  const double ra = 0.5 * std::hypot(a.length_m, a.width_m);
  for (const ObjectSpec& b : others) {
    if (b.carrier >= 0) continue;
    const double rb = 0.5 * std::hypot(b.length_m, b.width_m);
    const double d = std::hypot(a.position.x - b.position.x, a.position.z - b.position.z);
    if (d < 0.8 * (ra + rb) + 0.5) return true;
  }
  return false;
}

bool FitsWater(const ObjectSpec& o, const Scenery& s) {
  const double sn = std::sin(o.heading_rad), cs = std::cos(o.heading_rad);
  for (double a : {-0.5, 0.5}) {
    for (double b : {-0.5, 0.5}) {
      const double x = o.position.x + a * o.length_m * sn + b * o.width_m * cs;
      const double z = o.position.z + a * o.length_m * cs - b * o.width_m * sn;
      if (z < 1.5 || !InWater(s, x, z, 0.5)) return false;
    }
  }
  return true;
}

// Places one object satisfying `w`; appends it (a sailor after its carrier, a carried
// sailor after its boat). Returns the index of the object that satisfies `w`, or -1.
int PlaceOne(const Want& w, const Scenery& s, Rng& rng, bool may_carry_sailor,
             std::vector<ObjectSpec>* objects) {
  const bool sailor = w.category == Category::kSailor;
  const Category body_cat =
      sailor ? (rng.Bernoulli(0.4) ? Category::kKayak : Category::kBoat) : w.category;
  const CategoryInfo& info = InfoFor(body_cat);
  for (int attempt = 0; attempt < 40; ++attempt) {
    ObjectSpec o;
    o.category = body_cat;
    o.color = (!sailor && w.color) ? *w.color : rng.Pick(info.colors);
    const SizeClass size =
        (!sailor && w.size) ? *w.size : static_cast<SizeClass>(rng.UniformInt(0, 2));
    o.length_m = LengthForSize(body_cat, size, rng.Uniform());
    o.size = SizeClassFor(body_cat, o.length_m);
    o.variant = rng.UniformInt(0, body_cat == Category::kBoat ? 2 : 1);
    DeriveDimensions(&o, rng.Uniform(), rng.Uniform());
    const double d_lo = std::max(w.d_lo, info.min_distance_m);
    const double d_hi = std::min(w.d_hi, MaxDistance(s, w.category));
    if (d_hi <= d_lo) return -1;
    const double d = rng.Uniform(d_lo, d_hi);
    const double b = BearingFor(w, rng) * kDeg;
    o.position = {d * std::sin(b), kCameraHeightM, d * std::cos(b)};
    const Motion motion = w.motion ? *w.motion : RandomMotion(body_cat, rng, w.s_lo > 0);
    const double to_us = std::atan2(-o.position.x, -o.position.z);
    const double away = std::atan2(o.position.x, o.position.z);
    switch (motion) {
      case Motion::kApproaching:
        o.heading_rad = to_us + rng.Uniform(-35, 35) * kDeg;
        break;
      case Motion::kMovingAway:
        o.heading_rad = away + rng.Uniform(-35, 35) * kDeg;
        break;
      case Motion::kCrossing:
        o.heading_rad = away + (rng.Bernoulli(0.5) ? 90 : -90) * kDeg + rng.Uniform(-20, 20) * kDeg;
        break;
      case Motion::kStationary:
        // Moored or drifting along the channel.
        o.heading_rad = (rng.Bernoulli(0.5) ? 0.0 : M_PI) + rng.Uniform(-25, 25) * kDeg;
        break;
    }
    if (motion != Motion::kStationary) {
      const double lo = std::max({info.speed_lo_mps, w.s_lo, 0.6});
      const double hi = std::min(info.speed_hi_mps, w.s_hi);
      if (hi < lo) return -1;
      o.speed_mps = rng.Uniform(lo, hi);
    }
    if (!FitsWater(o, s) || Collides(o, *objects)) continue;
    objects->push_back(o);
    const int carrier = static_cast<int>(objects->size()) - 1;
    const bool add_sailor =
        sailor || (may_carry_sailor && (body_cat == Category::kKayak ||
                                        (body_cat == Category::kBoat && rng.Bernoulli(0.5))));
    if (add_sailor) {
      ObjectSpec p;
      p.category = Category::kSailor;
      p.color = (sailor && w.color) ? *w.color : rng.Pick(InfoFor(Category::kSailor).colors);
      p.length_m = rng.Uniform(1.55, 1.85);
      p.size = SizeClassFor(Category::kSailor, p.length_m);
      DeriveDimensions(&p, 0, 0);
      const double offset =
          body_cat == Category::kKayak ? 0.0 : rng.Uniform(-0.25, 0.05) * o.length_m;
      p.heading_rad = o.heading_rad;
      p.speed_mps = o.speed_mps;
      p.position =
          o.position + cv::Point3d(std::sin(o.heading_rad), 0, std::cos(o.heading_rad)) * offset;
      p.carrier = carrier;
      objects->push_back(p);
    }
    return sailor ? carrier + 1 : carrier;
  }
  return -1;
}

Want TargetWant(const data::Query& q) {
  Want w;
  w.category = *q.category;
  w.color = q.color;
  w.size = q.size;
  w.region = q.image_region;
  w.motion = q.motion;
  if (q.max_distance_m) w.d_hi = *q.max_distance_m / 1.15;
  if (q.min_distance_m) w.d_lo = *q.min_distance_m * 1.15 + 0.5;
  if (q.min_speed_mps) w.s_lo = *q.min_speed_mps + 0.5;
  return w;
}

}  // namespace

bool PlaceObjects(const QueryPlan& plan, const Scenery& s, Rng& rng,
                  std::vector<ObjectSpec>* objects, std::vector<int>* intended) {
  objects->clear();
  intended->clear();
  const data::Query& q = plan.query;
  const Category c = *q.category;
  const bool sailor_query = c == Category::kSailor;
  Want target = TargetWant(q);
  Want extra = target;  // matches the visual filters but loses on the superlative
  bool has_extra = false;
  const double cat_lo = InfoFor(c).min_distance_m, cat_hi = MaxDistance(s, c);
  switch (q.superlative) {
    case Superlative::kNearest:
    case Superlative::kFarthest: {
      const double lo = std::max(target.d_lo, cat_lo), hi = std::min(target.d_hi, cat_hi);
      if (hi < lo * 1.6) return false;
      const double split = rng.Uniform(lo * 1.25, hi / 1.25);
      const bool near = q.superlative == Superlative::kNearest;
      (near ? target.d_hi : target.d_lo) = near ? split / 1.12 : split * 1.12;
      (near ? extra.d_lo : extra.d_hi) = near ? split * 1.12 : split / 1.12;
      has_extra = true;
      break;
    }
    case Superlative::kFastest: {
      const CategoryInfo& info = InfoFor(c);
      const double split = rng.Uniform(info.speed_lo_mps + 0.8, info.speed_hi_mps - 0.8);
      target.s_lo = std::max(target.s_lo, split * 1.15);
      extra.s_hi = split / 1.15;
      if (!target.motion) target.motion = extra.motion = RandomMotion(c, rng, true);
      has_extra = true;
      break;
    }
    case Superlative::kLeftmost:
    case Superlative::kRightmost: {
      const double split = rng.Uniform(-15, 15);
      const bool left = q.superlative == Superlative::kLeftmost;
      (left ? target.b_hi : target.b_lo) = left ? split - 6 : split + 6;
      (left ? extra.b_lo : extra.b_hi) = left ? split + 6 : split - 6;
      has_extra = true;
      break;
    }
    case Superlative::kNone:
      break;
  }
  for (int i = 0; i < plan.num_targets; ++i) {
    const int placed = PlaceOne(target, s, rng, !sailor_query, objects);
    if (placed < 0) return false;
    intended->push_back(placed + 1);  // instances are indices + 1
  }
  const ObjectSpec first = (*objects)[intended->front() - 1];
  // Look-alikes: same category, colour and size as a target; only radar tells them apart.
  if (plan.radar_only || has_extra) {
    const int n = has_extra ? rng.UniformInt(1, 3) : rng.UniformInt(1, 3);
    for (int i = 0; i < n; ++i) {
      Want w = has_extra ? extra : target;
      if (!w.color) w.color = first.color;
      if (!w.size && !sailor_query) w.size = first.size;
      if (!has_extra) {
        std::vector<int> options;
        if (q.max_distance_m) options.push_back(0);
        if (q.min_distance_m) options.push_back(1);
        if (q.motion && CanMove(c)) options.push_back(2);
        if (q.min_speed_mps) options.push_back(3);
        if (options.empty()) break;
        switch (rng.Pick(options)) {
          case 0:
            w.d_lo = *q.max_distance_m * 1.25 + 1, w.d_hi = 1e9;
            break;
          case 1:
            w.d_hi = *q.min_distance_m / 1.25 - 0.5, w.d_lo = 0;
            break;
          case 2: {
            Motion m;
            do m = RandomMotion(c, rng, false);
            while (m == *q.motion);
            w.motion = m;
            w.s_lo = 0, w.s_hi = 1e9;
            break;
          }
          case 3:
            w.s_lo = 0, w.s_hi = std::max(0.65, *q.min_speed_mps / 1.3);
            break;
        }
      }
      if (PlaceOne(w, s, rng, !sailor_query, objects) < 0) return false;
    }
  }
  // Other distractors: break a visual filter (category, colour, size or region).
  const int n_other = rng.UniformInt(plan.num_targets > 6 ? 0 : 1, 5);
  for (int i = 0; i < n_other && objects->size() < 26; ++i) {
    Want w;
    std::vector<int> options = {0};
    if (q.color) options.push_back(1);
    if (q.size) options.push_back(2);
    if (q.image_region) options.push_back(3);
    const int pick = rng.Pick(options);
    if (pick == 0) {
      std::vector<double> cw = {0.25, 0.15, 0, 0.12, 0.25, 0.12, 0.06, 0.05};
      if (s.waterway == data::Waterway::kMoat) cw[static_cast<int>(Category::kShip)] = 0;
      if (sailor_query) cw[static_cast<int>(Category::kKayak)] = 0;
      cw[static_cast<int>(c)] = 0;
      w.category = static_cast<Category>(rng.Weighted(cw));
    } else {
      w = target;
      w.d_lo = 0, w.d_hi = 1e9, w.s_lo = 0, w.s_hi = 1e9, w.b_lo = -kMaxBearingDeg,
      w.b_hi = kMaxBearingDeg;
      w.motion.reset();
      if (pick == 1) {
        std::vector<std::string> colors;
        for (const std::string& col : InfoFor(c).colors)
          if (col != *q.color) colors.push_back(col);
        w.color = rng.Pick(colors);
      } else if (pick == 2) {
        w.size = static_cast<SizeClass>((static_cast<int>(*q.size) + rng.UniformInt(1, 2)) % 3);
      } else {
        w.region = static_cast<ImageRegion>(
            (static_cast<int>(*q.image_region) + rng.UniformInt(1, 2)) % 3);
      }
    }
    // A distractor that does not fit is simply left out.
    PlaceOne(w, s, rng, !sailor_query, objects);
  }
  for (size_t i = 0; i < objects->size(); ++i) (*objects)[i].instance = static_cast<int>(i) + 1;
  return true;
}

}  // namespace potamoi::synth
