// Deterministic random numbers for the synthetic generator.
//
// Every sample draws from its own stream, seeded from (dataset seed, sample index, purpose)
// through SplitMix64, so a sample's bytes do not depend on which thread made it or on the
// order samples were made. The engine is std::mt19937_64, whose output sequence the C++
// standard fixes; the uniform and normal helpers below are our own arithmetic (the std
// distributions' outputs are implementation-defined), so results are portable.
//
//   Rng rng = Rng::ForSample(seed, index, Stream::kLayout);
//   double d = rng.Uniform(3.0, 150.0);
//
// Not thread-safe; use one Rng per thread (they are cheap to create).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace potamoi::synth {

// One step of SplitMix64 (Steele, Lea and Flood 2014): a bijective 64-bit mixer.
inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Purposes of the per-sample streams; adding one never shifts the others.
enum class Stream : uint64_t {
  kScene = 1,   // waterway, lighting, background scenery
  kQuery = 2,   // query plan
  kLayout = 3,  // object placement (attempt number is mixed in)
  kRadar = 4,   // radar returns and clutter
  kPrompt = 5,  // sentence pattern and wording
  kRender = 6,  // texture noise
  kSplit = 7,   // split assignment
};

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}

  static uint64_t SampleSeed(uint64_t seed, uint64_t index, Stream stream, uint64_t sub = 0) {
    uint64_t h = SplitMix64(seed);
    h = SplitMix64(h ^ index);
    h = SplitMix64(h ^ static_cast<uint64_t>(stream));
    return SplitMix64(h ^ sub);
  }
  static Rng ForSample(uint64_t seed, uint64_t index, Stream stream, uint64_t sub = 0) {
    return Rng(SampleSeed(seed, index, stream, sub));
  }

  uint64_t Next() { return engine_(); }
  // Uniform in [0, 1), 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [lo, hi] (inclusive); the tiny modulo bias is irrelevant here.
  int UniformInt(int lo, int hi) {
    return lo + static_cast<int>(Next() % static_cast<uint64_t>(hi - lo + 1));
  }
  bool Bernoulli(double p) { return Uniform() < p; }
  // Standard normal by Box-Muller (one value per call; the pair's second half is dropped).
  double Normal() {
    double u1 = Uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  double Normal(double mean, double sigma) { return mean + sigma * Normal(); }
  // Index drawn with probability proportional to weights[i] (all >= 0, sum > 0).
  int Weighted(const std::vector<double>& weights) {
    double total = 0;
    for (double w : weights) total += w;
    double r = Uniform() * total;
    for (size_t i = 0; i < weights.size(); ++i) {
      if (r < weights[i]) return static_cast<int>(i);
      r -= weights[i];
    }
    return static_cast<int>(weights.size()) - 1;
  }
  template <typename T>
  const T& Pick(const std::vector<T>& items) {
    return items[static_cast<size_t>(UniformInt(0, static_cast<int>(items.size()) - 1))];
  }
  // Poisson by inversion; fine for the small means used here (< 100).
  int Poisson(double mean) {
    if (mean <= 0) return 0;
    if (mean > 60) return std::max(0, static_cast<int>(std::lround(Normal(mean, std::sqrt(mean)))));
    const double l = std::exp(-mean);
    int k = 0;
    double p = Uniform();
    while (p > l) {
      ++k;
      p *= Uniform();
    }
    return k;
  }

 private:
  std::mt19937_64 engine_;
};

}  // namespace potamoi::synth
