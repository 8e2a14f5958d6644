#include "engine/post/radar_cluster.h"

#include <algorithm>

namespace potamoi::engine::post {
namespace {

// numpy.median of field `f` over [first, last) (non-empty), reordering the range.
template <typename It>
float MedianOf(It first, It last, float RadarReturn::*f) {
  const auto less = [f](const RadarReturn& a, const RadarReturn& b) { return a.*f < b.*f; };
  const auto n = last - first;
  const It mid = first + n / 2;
  std::nth_element(first, mid, last, less);
  if (n % 2 == 1) return (*mid).*f;
  const float lower = (*std::max_element(first, mid, less)).*f;
  return static_cast<float>((static_cast<double>(lower) + (*mid).*f) / 2);
}

}  // namespace

RadarCluster NearestRadarCluster(std::vector<RadarReturn>* returns) {
  RadarCluster c;
  const size_t n = returns->size();
  if (n == 0) return c;
  auto& r = *returns;
  std::sort(r.begin(), r.end(),
            [](const RadarReturn& a, const RadarReturn& b) { return a.range_m < b.range_m; });
  size_t begin = 0, end = 1;  // the nearest return alone unless a cluster qualifies
  for (size_t start = 0, i = 1; i <= n; ++i) {
    const bool gap = i == n || r[i].range_m - r[i - 1].range_m >
                                   std::max(kClusterGapM, kClusterGapFraction * r[i - 1].range_m);
    if (!gap) continue;
    if (i - start >= static_cast<size_t>(kMinClusterReturns)) {
      begin = start;
      end = i;
      break;
    }
    start = i;
  }
  const auto first = r.begin() + static_cast<std::ptrdiff_t>(begin);
  const auto last = r.begin() + static_cast<std::ptrdiff_t>(end);
  c.count = static_cast<int>(end - begin);
  c.range_m = MedianOf(first, last, &RadarReturn::range_m);
  c.velocity_mps = MedianOf(first, last, &RadarReturn::velocity_mps);
  return c;
}

}  // namespace potamoi::engine::post
