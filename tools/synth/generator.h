// potamoi-synth's core: one seeded, deterministic WaterVG sample (frame + prompt + ground
// truth) from (options, sample index). The load-test client calls it to make requests on
// the fly; the `generate` command writes its output with data::DatasetWriter.
//
//   SynthOptions opt;  opt.seed = 7;  opt.width = 640;  opt.height = 360;
//   Scene scene = GenerateScene(opt, 42);
//   // scene.image (BGR), scene.radar, scene.calibration, scene.annotation
//
// The same options and index always give the same Scene, whatever thread calls it:
// every random draw comes from per-sample streams (rng.h). Thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/sample.h"
#include "opencv2/core/mat.hpp"

namespace potamoi::synth {

inline constexpr char kGeneratorName[] = "potamoi-synth 0.1";

struct SynthOptions {
  uint64_t seed = 7;
  int width = 1920, height = 1080;
  // Dataset size the splits are scaled to (WaterVG's by default).
  int num_samples = 11568;
  // Probability that a non-category query is built to need the radar (look-alike
  // distractors differing only in distance or motion).
  double radar_only_p = 0.6;
};

struct Scene {
  std::string frame_id;  // "%06d" of the sample index
  cv::Mat image;         // CV_8UC3 BGR, height x width
  std::vector<data::RadarPoint> radar;
  data::Calibration calibration;
  data::Annotation annotation;  // one prompt on this frame; id = frame_id + "_0"
  cv::Mat instance_map;         // CV_16U, 0 = background, else SceneObject::instance
  bool radar_only = false;      // IsRadarOnly(query, objects)
};

Scene GenerateScene(const SynthOptions& options, uint64_t sample_index);

// WaterVG's split sizes (9,254 / 578 / 1,736 of 11,568) scaled to n: {train, val, test},
// val and test rounded to nearest, train the rest.
std::array<int, 3> SplitCounts(int num_samples);
// Split of every index < num_samples: a seeded permutation, the first val-count indices of
// it val, the next test-count test, the rest train.
std::vector<data::Split> AssignSplits(uint64_t seed, int num_samples);
// The same for one index in O(num_samples); indices >= num_samples are train.
data::Split SplitFor(uint64_t seed, int num_samples, uint64_t index);

std::string FrameId(uint64_t sample_index);

}  // namespace potamoi::synth
