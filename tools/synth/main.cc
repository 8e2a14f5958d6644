// potamoi-synth: seeded, deterministic WaterVG-format synthetic data.
//
//   potamoi-synth generate --out DIR --num N --seed S [--width 1920 --height 1080]
//                          [--jpeg-quality 90] [--threads T] [--train-only]
//   potamoi-synth stats DIR [--json]
#include <cstdio>
#include <iostream>
#include <string>

#include "CLI/CLI.hpp"
#include "opencv2/core/utility.hpp"
#include "tools/synth/dataset_gen.h"
#include "tools/synth/stats.h"

namespace {

int RunGenerate(potamoi::synth::GenerateOptions options, bool quiet) {
  if (!quiet) {
    options.progress = [n = options.num_samples](int done) {
      if (done % 100 == 0 || done == n) std::fprintf(stderr, "\r%d / %d", done, n);
      if (done == n) std::fprintf(stderr, "\n");
    };
  }
  const absl::Status s = potamoi::synth::GenerateDataset(options);
  if (!s.ok()) {
    std::cerr << "potamoi-synth generate: " << s << "\n";
    return 1;
  }
  return 0;
}

int RunStats(const std::string& dir, bool json, bool radar) {
  absl::StatusOr<potamoi::synth::DatasetStats> st = potamoi::synth::ComputeStats(dir, radar);
  if (!st.ok()) {
    std::cerr << "potamoi-synth stats: " << st.status() << "\n";
    return 1;
  }
  if (json) {
    std::cout << potamoi::synth::StatsToJson(*st).dump(2) << "\n";
  } else {
    std::cout << potamoi::synth::FormatStatsText(*st);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Our threads are the parallelism; OpenCV's own pool would only oversubscribe.
  cv::setNumThreads(0);
  CLI::App app{"potamoi-synth: deterministic synthetic WaterVG data (camera + 4D radar + prompt)"};
  app.require_subcommand(1);

  potamoi::synth::GenerateOptions gen;
  std::string out;
  bool quiet = false;
  CLI::App* generate = app.add_subcommand("generate", "write a dataset (docs/dataset.md layout)");
  generate->add_option("--out", out, "output directory")->required();
  generate->add_option("--num", gen.num_samples, "number of samples (one prompt per frame)")
      ->required()
      ->check(CLI::PositiveNumber);
  generate->add_option("--seed", gen.synth.seed, "dataset seed")->capture_default_str();
  generate->add_option("--width", gen.synth.width, "image width (intrinsics scale with it)")
      ->capture_default_str();
  generate->add_option("--height", gen.synth.height, "image height")->capture_default_str();
  generate->add_option("--jpeg-quality", gen.jpeg_quality, "JPEG quality 1-100")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  generate
      ->add_option("--threads", gen.threads,
                   "worker threads (0 = all cores); output is identical for any value")
      ->capture_default_str();
  generate
      ->add_option("--radar-only-p", gen.synth.radar_only_p,
                   "probability a non-category query is built to need the radar")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  generate->add_flag("--train-only", gen.train_only,
                     "every sample in the train split (an extra training set of fresh scenes)");
  generate->add_flag("--quiet", quiet, "no progress on stderr");

  std::string dir;
  bool json = false, no_radar = false;
  CLI::App* stats = app.add_subcommand("stats", "print dataset distributions (WaterVG figure)");
  stats->add_option("dir", dir, "dataset directory")->required();
  stats->add_flag("--json", json, "print JSON instead of text");
  stats->add_flag("--no-radar", no_radar, "skip reading radar files");

  CLI11_PARSE(app, argc, argv);
  try {
    if (*generate) {
      gen.out = out;
      return RunGenerate(gen, quiet);
    }
    return RunStats(dir, json, !no_radar);
  } catch (const std::exception& e) {
    std::cerr << "potamoi-synth: internal error: " << e.what() << "\n";
    return 1;
  }
}
