// Prometheus text exposition format 0.0.4: "# HELP", "# TYPE", then one line per sample;
// histograms as <name>_bucket{le="..."} (cumulative, ending at +Inf), <name>_sum and
// <name>_count. Label values escape \, " and newline; help text escapes \ and newline.
// Numbers use the shortest decimal form that round-trips, and NaN / +Inf / -Inf.
#pragma once

#include <string>
#include <vector>

#include "server/metrics/registry.h"

namespace potamoi::server::metrics {

// The Content-Type header value of a scrape answer.
inline constexpr char kTextContentType[] = "text/plain; version=0.0.4; charset=utf-8";

class TextSerializer {
 public:
  // Families with no members are written as HELP/TYPE only. Thread-safe (stateless).
  std::string Serialize(const std::vector<MetricFamily>& families) const;
};

// Exposed for tests.
std::string FormatDouble(double value);
std::string EscapeLabelValue(const std::string& value);

}  // namespace potamoi::server::metrics
