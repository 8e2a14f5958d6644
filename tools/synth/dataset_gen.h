// Writes a synthetic WaterVG dataset to disk with data::DatasetWriter: N samples
// (one frame and one prompt each) generated in parallel. The bytes on disk depend only on
// the options other than `threads`.
//
//   GenerateOptions g;  g.out = "/tmp/ds";  g.num_samples = 100;  g.synth.seed = 7;
//   absl::Status s = GenerateDataset(g);
//
// Thread-safe as long as two calls do not write the same directory.
#pragma once

#include <filesystem>
#include <functional>

#include "absl/status/status.h"
#include "tools/synth/generator.h"

namespace potamoi::synth {

struct GenerateOptions {
  std::filesystem::path out;
  int num_samples = 100;
  int jpeg_quality = 90;
  int threads = 1;     // worker threads; 0 = hardware concurrency
  SynthOptions synth;  // synth.num_samples is overridden by num_samples
  // Every sample in the train split: an extra training set of fresh scenes, validated and
  // tested on another set. The scenes are the same as without it; only the split differs.
  bool train_only = false;
  // Called after each sample with the number done so far (from worker threads, serialised).
  std::function<void(int)> progress;
};

// InvalidArgument on bad options (num_samples < 1, quality outside [1, 100], image smaller
// than 64x36); otherwise the first writer error, or OK.
absl::Status GenerateDataset(const GenerateOptions& options);

}  // namespace potamoi::synth
