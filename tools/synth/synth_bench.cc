// Generation throughput: GenerateScene (render + radar + prompt + masks) per sample, and
// the same plus JPEG encoding, at 640x360 and 1920x1080, on one thread.
#include <vector>

#include "benchmark/benchmark.h"
#include "opencv2/core/utility.hpp"
#include "opencv2/imgcodecs.hpp"
#include "tools/synth/generator.h"

namespace {

void BM_GenerateScene(benchmark::State& state) {
  cv::setNumThreads(0);
  potamoi::synth::SynthOptions opt;
  opt.width = static_cast<int>(state.range(0));
  opt.height = static_cast<int>(state.range(1));
  opt.num_samples = 0;
  const bool encode = state.range(2) != 0;
  uint64_t index = 0;
  std::vector<uchar> jpeg;
  for (auto _ : state) {
    potamoi::synth::Scene scene = potamoi::synth::GenerateScene(opt, index++);
    if (encode) cv::imencode(".jpg", scene.image, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
    benchmark::DoNotOptimize(scene.radar.data());
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_GenerateScene)
    ->Args({640, 360, 0})
    ->Args({640, 360, 1})
    ->Args({1920, 1080, 0})
    ->Args({1920, 1080, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
