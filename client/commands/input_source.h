// Where bench and stream get their frames: a WaterVG-format dataset, a directory of
// images with radar CSVs, one set of files, or the synthetic generator (tools/synth).
#pragma once

#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "client/rpc/inputs.h"

namespace potamoi::client {

struct InputFlags {
  std::string dataset;              // WaterVG-format dataset
  std::string split = "val";        // with --dataset: train | val | test | all; an empty split
                                    // falls back to test, train, val
  std::string frames_dir;           // images (+ same-stem radar CSV / calib txt)
  std::string image, radar, calib;  // one frame; --calib also serves --frames-dir
  std::string prompt;               // overrides the samples' prompts
  int synthetic = 0;                // generate this many scenes
  int synth_width = 640, synth_height = 360;
  uint64_t synth_seed = 1;
  int limit = 16;  // at most this many inputs (0 = all)
};

// Adds --dataset, --split, --frames-dir, --image, --radar, --calib, --prompt, --synthetic,
// --synth-width, --synth-height, --synth-seed and --limit to `app`.
void AddInputFlags(CLI::App* app, InputFlags* flags);

// Whether this build links the synthetic generator (tools_synth).
bool HaveSynthetic();

struct LoadedInputs {
  std::vector<rpc::FrameInput> frames;
  std::string description;  // for report headers: "dataset data/synth (val, 16 samples)"
};

// Loads the inputs: one per dataset sample (`per_frame` = false, for bench) or one per
// distinct frame in frame-id order (`per_frame` = true, for stream; the prompt is --prompt
// or the first sample's). InvalidArgument when no source or several are given, or when a
// source yields nothing; errors of the loaders otherwise.
absl::StatusOr<LoadedInputs> LoadInputs(const InputFlags& flags, bool per_frame);

// A stream carries one calibration, its config's (the first input's; Frame has none), so a
// usage error when an input has another calibration, or radar points while the first input
// has no calibration: their points would be projected wrongly, or refused, frame by frame.
absl::Status CheckOneCalibration(const std::vector<rpc::FrameInput>& inputs);

}  // namespace potamoi::client
