// Query planning and object placement. The generator first draws a structured query (what
// will be asked), then builds a scene around it: targets that satisfy it, look-alike
// distractors that differ from the targets only in distance or motion (so the query needs
// the radar), other distractors that break a visual filter, and sailors in boats and kayaks.
// Whether the plan worked is decided afterwards by rendering and EvaluateQuery.
//
// Pure functions of their arguments and the Rng; thread-safe.
#pragma once

#include <vector>

#include "data/sample.h"
#include "tools/synth/camera_model.h"
#include "tools/synth/object_model.h"
#include "tools/synth/rng.h"
#include "tools/synth/scene_render.h"

namespace potamoi::synth {

struct QueryPlan {
  data::Query query;
  data::QueryType type = data::QueryType::kCategory;
  int num_targets = 1;
  bool radar_only = false;  // add look-alikes that only the radar attributes separate
};

// Draws a query for the waterway (no ships in moats). `radar_only_p` is the probability
// that a non-category query is built radar-only.
QueryPlan SampleQueryPlan(data::Waterway waterway, double radar_only_p, Rng& rng);

// Places the plan's objects. Instances are numbered from 1 in list order. Returns false when
// the objects did not fit (the caller retries with another draw); *intended lists the
// instances meant as targets.
bool PlaceObjects(const QueryPlan& plan, const Scenery& scenery, Rng& rng,
                  std::vector<ObjectSpec>* objects, std::vector<int>* intended);

}  // namespace potamoi::synth
