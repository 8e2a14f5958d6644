// What the prompt checks cost per request, beside the network's tens of milliseconds: the
// colour map Prepare builds for a prompt that names a colour (HSV conversion and naming of
// the frame resized for the model), CheckColors' shares for an answer's boxes (a
// summed-area table, then two lookups a box), and reading the prompt, which every Run
// does again for each of the four checks (not cached with the prompt's features).
//
//   build/engine/post/engine_checks_bench [--benchmark_filter=MapColor]
#include <random>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "engine/post/color_check.h"
#include "engine/post/count_check.h"
#include "engine/post/position_check.h"
#include "engine/post/radar_check.h"
#include "opencv2/core.hpp"

namespace potamoi::engine::post {
namespace {

cv::Mat RandomFrame(int width, int height) {
  cv::Mat rgb(height, width, CV_8UC3);
  cv::randu(rgb, cv::Scalar::all(0), cv::Scalar::all(256));
  return rgb;
}

// Arguments: content width, height (the shipped model's 640 x 384).
void BM_MapColor(benchmark::State& state) {
  const cv::Mat rgb =
      RandomFrame(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  for (auto _ : state) {
    ColorMap m = MapColor(rgb, ColorName::kRed, 1, 1);
    benchmark::DoNotOptimize(m.hits.data());
  }
}
BENCHMARK(BM_MapColor)->Args({640, 384})->Unit(benchmark::kMicrosecond);

// Arguments: content width, height, boxes in the answer.
void BM_CheckColors(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  const ColorMap m = MapColor(RandomFrame(w, h), ColorName::kRed, 1, 1);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> x(0, w - 40), y(0, h - 40), size(4, 40), score(0, 1);
  std::vector<ColorAnswer> answers(static_cast<size_t>(state.range(2)));
  for (ColorAnswer& a : answers) {
    const float x1 = x(rng), y1 = y(rng);
    a = {score(rng), {x1, y1, x1 + size(rng), y1 + size(rng)}};
  }
  for (auto _ : state) {
    std::vector<ColorVerdict> v = CheckColors(m, answers);
    benchmark::DoNotOptimize(v.data());
  }
}
BENCHMARK(BM_CheckColors)->Args({640, 384, 100})->Unit(benchmark::kMicrosecond);

// The four checks' prompt readings of one request, on a prompt that names a colour, a
// position, a distance, a motion and a count.
void BM_ParsePromptChecks(benchmark::State& state) {
  const std::string prompt =
      "the two red boats on the left approaching us within 30 meters, moving faster than 2 m/s";
  for (auto _ : state) {
    benchmark::DoNotOptimize(ParseColor(prompt));
    benchmark::DoNotOptimize(ParsePositionConstraints(prompt));
    benchmark::DoNotOptimize(ParseRadarConstraints(prompt));
    benchmark::DoNotOptimize(ParseTargetCount(prompt));
  }
}
BENCHMARK(BM_ParsePromptChecks)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace potamoi::engine::post

BENCHMARK_MAIN();
