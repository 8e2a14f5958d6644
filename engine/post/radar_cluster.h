// The range and radial velocity of one grounded target from the radar returns in its
// region (its box, or its mask within the box): the nearest cluster in range that holds
// at least two returns.
//
//   std::vector<RadarReturn> returns = ...;   // reordered in place
//   RadarCluster c = NearestRadarCluster(&returns);
//
// Why not the median of every return: a predicted (or even the ground-truth) mask also
// covers returns from behind the target (shore, structures, other objects seen past its
// silhouette, multipath ghosts), and the median lands between target and background. On
// the synthetic test split with ground-truth masks, the median is off by 2.3 m (median
// absolute error), this cluster by 0.5 m (docs/engine.md, post-processing).
//
// Clusters split where the sorted ranges jump by more than max(1.5 m, 5 % of the range);
// a lone return is clutter or noise unless no two returns agree, then the nearest one is
// used. The statistics are the medians (numpy's) of the chosen cluster.
#pragma once

#include <vector>

namespace potamoi::engine::post {

struct RadarReturn {
  float range_m = 0, velocity_mps = 0;
};

struct RadarCluster {
  int count = 0;  // returns in the chosen cluster; 0 when there were none
  float range_m = 0, velocity_mps = 0;
};

inline constexpr float kClusterGapM = 1.5f;
inline constexpr float kClusterGapFraction = 0.05f;
inline constexpr int kMinClusterReturns = 2;

RadarCluster NearestRadarCluster(std::vector<RadarReturn>* returns);

}  // namespace potamoi::engine::post
