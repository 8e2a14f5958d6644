// WaterScenes radar point-cloud CSV (radar/<frame>.csv), see docs/dataset.md.
//
// Writing emits the header
//   timestamp,range,doppler,azimuth,elevation,power,x,y,z,comp_height,comp_velocity,u,v,label,instance
// and one row per point, every number in its shortest exact form (floats parse back to the
// identical float; timestamp is a double), so write -> read is lossless and deterministic.
//
// Reading looks columns up by header name: order may differ, extra columns are ignored,
// `rcs` is accepted for `power`. Required columns: range, doppler, azimuth, elevation,
// power (or rcs), x, y, z. Optional columns default to the RadarPoint defaults when absent:
// timestamp (0), comp_height (0), comp_velocity (0), u and v (-1), label and instance (-1).
// label/instance accept integer-valued numbers ("3" or "3.0"). Blank lines are skipped and
// CRLF line ends are accepted. Errors are InvalidArgument and name the source, the 1-based
// line (the header is line 1) and the column, e.g.
//   "radar/000001.csv:4: column 'doppler': 'abc' is not a finite number".
//
// All functions are thread-safe (no shared state).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "data/sample.h"

namespace potamoi::data {

std::string FormatRadarCsv(const std::vector<RadarPoint>& points);
// `source` (a file name) prefixes error messages.
absl::StatusOr<std::vector<RadarPoint>> ParseRadarCsv(std::string_view text,
                                                      std::string_view source = "radar.csv");

// File wrappers: NotFound when the file is missing; errors otherwise as above.
absl::StatusOr<std::vector<RadarPoint>> ReadRadarCsv(const std::filesystem::path& path);
absl::Status WriteRadarCsv(const std::filesystem::path& path,
                           const std::vector<RadarPoint>& points);

}  // namespace potamoi::data
