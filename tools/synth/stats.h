// Dataset statistics in the shape of WaterVG's dataset figure: targets per prompt,
// referred categories, sentence patterns, query types, prompt lengths in words, waterways,
// lighting, splits, the fraction of radar-only queries and radar cloud sizes. Works on any
// WaterVG-format directory; the radar-only fraction needs annotations with `objects` and
// `query` (those without count as not radar-only).
//
//   absl::StatusOr<DatasetStats> s = ComputeStats("/data/watervg");
//   std::cout << FormatStatsText(*s);
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "absl/status/statusor.h"
#include "nlohmann/json.hpp"

namespace potamoi::synth {

struct DatasetStats {
  int num_samples = 0;
  int num_targets = 0;
  std::map<int, int> targets_per_prompt;  // count -> samples
  std::map<std::string, int> categories;  // referred targets by category
  std::map<std::string, int> sentence_patterns;
  std::map<std::string, int> query_types;
  std::map<std::string, int> prompt_lengths;  // bucket label -> samples
  int min_words = 0, max_words = 0;
  double mean_words = 0;
  std::map<std::string, int> waterways;
  std::map<std::string, int> lighting;
  std::map<std::string, int> splits;
  int radar_only = 0;
  int uses_radar = 0;            // queries mentioning distance, motion or speed
  double mean_radar_points = 0;  // per frame (0 when no radar files were read)
  double labelled_point_fraction = 0;
};

// Reads every sample of every split (annotations, and the radar file of each frame when
// read_radar). NotFound / InvalidArgument from the reader.
absl::StatusOr<DatasetStats> ComputeStats(const std::filesystem::path& root,
                                          bool read_radar = true);

std::string FormatStatsText(const DatasetStats& stats);
nlohmann::ordered_json StatsToJson(const DatasetStats& stats);

}  // namespace potamoi::synth
