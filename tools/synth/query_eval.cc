#include "tools/synth/query_eval.h"

#include <algorithm>

namespace potamoi::synth {
namespace {

using data::Superlative;

bool Matches(const data::Query& q, const data::SceneObject& o) {
  if (!o.visible) return false;
  if (q.category && *q.category != o.category) return false;
  if (q.color && *q.color != o.color) return false;
  if (q.size && *q.size != o.size) return false;
  if (q.image_region && *q.image_region != o.image_region) return false;
  if (q.motion && *q.motion != o.motion) return false;
  if (q.max_distance_m && !(o.distance_m <= *q.max_distance_m)) return false;
  if (q.min_distance_m && !(o.distance_m > *q.min_distance_m)) return false;
  if (q.min_speed_mps && !(o.speed_mps > *q.min_speed_mps)) return false;
  return true;
}

// Sort key: smaller is better.
float Key(Superlative s, const data::SceneObject& o) {
  const float center_x = (o.box[0] + o.box[2]) * 0.5f;
  switch (s) {
    case Superlative::kNone:
    case Superlative::kNearest:
      return o.distance_m;
    case Superlative::kFarthest:
      return -o.distance_m;
    case Superlative::kFastest:
      return -o.speed_mps;
    case Superlative::kLeftmost:
      return center_x;
    case Superlative::kRightmost:
      return -center_x;
  }
  return 0;
}

}  // namespace

std::vector<int> EvaluateQuery(const data::Query& query,
                               const std::vector<data::SceneObject>& objects) {
  std::vector<const data::SceneObject*> candidates;
  for (const data::SceneObject& o : objects)
    if (Matches(query, o)) candidates.push_back(&o);
  if (query.superlative != Superlative::kNone || query.count > 0) {
    std::stable_sort(candidates.begin(), candidates.end(),
                     [&](const data::SceneObject* a, const data::SceneObject* b) {
                       const float ka = Key(query.superlative, *a), kb = Key(query.superlative, *b);
                       if (ka != kb) return ka < kb;
                       return a->instance < b->instance;
                     });
    const size_t k = static_cast<size_t>(std::max(query.count, 1));
    if (candidates.size() > k) candidates.resize(k);
  }
  std::vector<int> ids;
  ids.reserve(candidates.size());
  for (const data::SceneObject* o : candidates) ids.push_back(o->instance);
  std::sort(ids.begin(), ids.end());
  return ids;
}

data::Query CameraOnlyQuery(const data::Query& query) {
  data::Query q = query;
  q.motion.reset();
  q.max_distance_m.reset();
  q.min_distance_m.reset();
  q.min_speed_mps.reset();
  if (q.superlative == Superlative::kNearest || q.superlative == Superlative::kFarthest ||
      q.superlative == Superlative::kFastest) {
    q.superlative = Superlative::kNone;
    // "the two nearest boats" without distance is "two boats": ordering falls back to none.
  }
  return q;
}

bool UsesRadarAttributes(const data::Query& q) {
  return q.motion || q.max_distance_m || q.min_distance_m || q.min_speed_mps ||
         q.superlative == Superlative::kNearest || q.superlative == Superlative::kFarthest ||
         q.superlative == Superlative::kFastest;
}

bool IsRadarOnly(const data::Query& query, const std::vector<data::SceneObject>& objects) {
  if (!UsesRadarAttributes(query)) return false;
  data::Query camera = CameraOnlyQuery(query);
  // Without the radar ordering a camera reader would take all look-alikes.
  if (camera.superlative == Superlative::kNone) camera.count = 0;
  return EvaluateQuery(camera, objects) != EvaluateQuery(query, objects);
}

}  // namespace potamoi::synth
