// Ground truth from a structured query: which scene objects a data::Query refers to.
//
// Semantics (the generator and every re-check use exactly this):
//  - Only objects with visible == true are candidates.
//  - Filters: category, color, size, image_region and motion match by equality;
//    max_distance_m keeps distance_m <= max; min_distance_m keeps distance_m > min;
//    min_speed_mps keeps speed_mps > min. Unset filters match everything.
//  - superlative == kNone and count == 0: every candidate.
//  - Otherwise the candidates are ordered by the superlative (nearest: distance ascending,
//    farthest: descending, fastest: speed descending, leftmost / rightmost: box centre x
//    ascending / descending; kNone with count > 0: nearest first), ties broken by the lower
//    instance id, and the first max(count, 1) are kept.
//  - The result is sorted by instance id.
//
// Pure functions, thread-safe.
#pragma once

#include <vector>

#include "data/sample.h"

namespace potamoi::synth {

std::vector<int> EvaluateQuery(const data::Query& query,
                               const std::vector<data::SceneObject>& objects);

// The query without its radar-only parts (distance and speed filters, motion, and the
// nearest / farthest / fastest superlatives): what a camera-only reader could resolve.
data::Query CameraOnlyQuery(const data::Query& query);

// True when the query mentions distance, motion or speed.
bool UsesRadarAttributes(const data::Query& query);

// True when the query uses radar attributes and dropping them changes the referred set:
// a camera alone cannot resolve it (look-alike distractors differ only in distance or
// motion).
bool IsRadarOnly(const data::Query& query, const std::vector<data::SceneObject>& objects);

}  // namespace potamoi::synth
