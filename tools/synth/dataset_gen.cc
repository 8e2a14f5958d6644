#include "tools/synth/dataset_gen.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "data/dataset_io.h"

namespace potamoi::synth {

absl::Status GenerateDataset(const GenerateOptions& options) {
  if (options.num_samples < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("--num: expected >= 1, got ", options.num_samples));
  }
  if (options.jpeg_quality < 1 || options.jpeg_quality > 100) {
    return absl::InvalidArgumentError(
        absl::StrCat("--jpeg-quality: expected 1..100, got ", options.jpeg_quality));
  }
  if (options.synth.width < 64 || options.synth.height < 36) {
    return absl::InvalidArgumentError(absl::StrCat("image size: expected at least 64x36, got ",
                                                   options.synth.width, "x", options.synth.height));
  }
  SynthOptions synth = options.synth;
  synth.num_samples = options.num_samples;

  data::DatasetInfo info;
  info.generator = kGeneratorName;
  info.seed = synth.seed;
  info.image_width = synth.width;
  info.image_height = synth.height;
  info.num_samples = options.num_samples;
  absl::StatusOr<data::DatasetWriter> writer_or = data::DatasetWriter::Create(options.out, info);
  if (!writer_or.ok()) return writer_or.status();
  data::DatasetWriter writer = std::move(writer_or).value();

  const std::vector<data::Split> splits =
      options.train_only ? std::vector<data::Split>(options.num_samples, data::Split::kTrain)
                         : AssignSplits(synth.seed, options.num_samples);
  std::mutex mu;
  absl::Status first_error;  // guarded by mu
  int done = 0;              // guarded by mu
  std::atomic<int> next{0};
  auto work = [&] {
    try {
      for (int i = next++; i < options.num_samples; i = next++) {
        {
          std::lock_guard<std::mutex> lock(mu);
          if (!first_error.ok()) return;
        }
        // SplitFor is O(N); the split table was made once above.
        SynthOptions one = synth;
        one.num_samples = 0;
        Scene scene = GenerateScene(one, static_cast<uint64_t>(i));
        scene.annotation.split = splits[static_cast<size_t>(i)];
        std::lock_guard<std::mutex> lock(mu);
        absl::Status s = writer.WriteFrame(scene.frame_id, scene.image, options.jpeg_quality,
                                           scene.radar, scene.calibration);
        if (s.ok()) s = writer.WriteSample(scene.annotation);
        if (!s.ok()) {
          if (first_error.ok()) first_error = s;
          return;
        }
        ++done;
        if (options.progress) options.progress(done);
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mu);
      if (first_error.ok()) first_error = absl::InternalError(absl::StrCat("generate: ", e.what()));
    }
  };
  int threads = options.threads > 0
                    ? options.threads
                    : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, options.num_samples);
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (!first_error.ok()) return first_error;
  return writer.Finish();
}

}  // namespace potamoi::synth
