// Printers for bench results, in the manner of llama-bench: a markdown table for people,
// CSV and JSON for tools, and the latency-throughput plot.
//
// Thread-safe: pure functions.
#pragma once

#include <string>
#include <vector>

#include "client/bench/load_generator.h"
#include "client/output/table.h"
#include "nlohmann/json.hpp"
#include "opencv2/core/mat.hpp"

namespace potamoi::client::bench {

// The compact table printed to stdout: level, throughput, goodput (with an SLO),
// latency percentiles, the server's queue / compute breakdown, batch size, energy, errors.
output::Table SummaryTable(const std::vector<LevelResult>& results, double slo_ms);
// Every figure, one row per level (--csv).
output::Table FullTable(const std::vector<LevelResult>& results);
// {"config": config, "levels": [{...every figure..., "errors": {"UNAVAILABLE": 3}}]}.
nlohmann::ordered_json ResultsToJson(const std::vector<LevelResult>& results,
                                     const nlohmann::ordered_json& config);
// Latency (p50, p90, p99) against throughput, one point per level, labelled.
cv::Mat LatencyThroughputPlot(const std::vector<LevelResult>& results, const std::string& title);

}  // namespace potamoi::client::bench
