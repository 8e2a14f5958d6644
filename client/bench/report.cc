#include "client/bench/report.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/output/plot.h"

namespace potamoi::client::bench {
namespace {

using output::FormatFixed;

std::string Errors(const Summary& s) {
  std::vector<std::string> parts;
  for (const auto& [name, n] : s.errors) parts.push_back(absl::StrCat(name, ":", n));
  return parts.empty() ? "0" : absl::StrJoin(parts, " ");
}

// The rate as given (0.05/s, not a rounded 0.1 or 0.0), as in the level's label.
std::string Offered(const LevelResult& r) {
  return r.spec.open_loop ? absl::StrCat(r.spec.rate) : std::to_string(r.spec.concurrency);
}

}  // namespace

output::Table SummaryTable(const std::vector<LevelResult>& results, double slo_ms) {
  std::vector<std::string> head = {"level", "req/s"};
  if (slo_ms > 0) head.push_back(absl::StrCat("good/s@", FormatFixed(slo_ms, 0), "ms"));
  for (const char* h : {"p50 ms", "p90 ms", "p95 ms", "p99 ms", "queue ms", "infer ms", "batch",
                        "mJ/req", "ok", "errors", "stable"}) {
    head.push_back(h);
  }
  output::Table t(head);
  for (const LevelResult& r : results) {
    const Summary& s = r.summary;
    std::vector<std::string> row = {r.spec.Label(), FormatFixed(s.throughput_rps, 2)};
    if (slo_ms > 0) row.push_back(FormatFixed(s.goodput_rps, 2));
    for (double v : {s.latency_ms.p50, s.latency_ms.p90, s.latency_ms.p95, s.latency_ms.p99,
                     s.queue_ms, s.inference_ms}) {
      row.push_back(FormatFixed(v, 1));
    }
    row.push_back(FormatFixed(s.batch_size, 2));
    row.push_back(FormatFixed(1000 * s.energy_joules, 2));
    row.push_back(std::to_string(s.ok));
    row.push_back(Errors(s) + (s.dropped > 0 ? absl::StrCat(" dropped:", s.dropped) : ""));
    row.push_back(r.stable ? "yes" : absl::StrCat("no (", r.windows, ")"));
    t.AddRow(std::move(row));
  }
  return t;
}

output::Table FullTable(const std::vector<LevelResult>& results) {
  output::Table t({"level",          "mode",
                   "offered",        "arrivals",
                   "windows",        "measured_windows",
                   "stable",         "seconds",
                   "sent",           "late",
                   "completed",      "ok",
                   "dropped",        "throughput_rps",
                   "goodput_rps",    "within_slo",
                   "p50_ms",         "p90_ms",
                   "p95_ms",         "p99_ms",
                   "mean_ms",        "min_ms",
                   "max_ms",         "queue_ms",
                   "preprocess_ms",  "inference_ms",
                   "postprocess_ms", "server_total_ms",
                   "batch_size",     "energy_j_per_req",
                   "errors"});
  for (const LevelResult& r : results) {
    const Summary& s = r.summary;
    std::vector<std::string> row = {r.spec.Label(),
                                    r.spec.open_loop ? "open" : "closed",
                                    Offered(r),
                                    r.spec.open_loop ? r.spec.arrivals : "",
                                    std::to_string(r.windows),
                                    std::to_string(r.measured_windows),
                                    r.stable ? "1" : "0",
                                    FormatFixed(s.seconds, 3),
                                    std::to_string(r.sent),
                                    std::to_string(r.late),
                                    std::to_string(s.completed),
                                    std::to_string(s.ok),
                                    std::to_string(s.dropped),
                                    FormatFixed(s.throughput_rps, 3),
                                    FormatFixed(s.goodput_rps, 3),
                                    std::to_string(s.within_slo)};
    for (double v : {s.latency_ms.p50, s.latency_ms.p90, s.latency_ms.p95, s.latency_ms.p99,
                     s.latency_ms.mean, s.latency_ms.min, s.latency_ms.max, s.queue_ms,
                     s.preprocess_ms, s.inference_ms, s.postprocess_ms, s.server_total_ms}) {
      row.push_back(FormatFixed(v, 3));
    }
    row.push_back(FormatFixed(s.batch_size, 3));
    row.push_back(FormatFixed(s.energy_joules, 6));
    row.push_back(Errors(s));
    t.AddRow(std::move(row));
  }
  return t;
}

nlohmann::ordered_json ResultsToJson(const std::vector<LevelResult>& results,
                                     const nlohmann::ordered_json& config) {
  nlohmann::ordered_json j;
  j["config"] = config;
  nlohmann::ordered_json levels = nlohmann::ordered_json::array();
  for (const LevelResult& r : results) {
    const Summary& s = r.summary;
    nlohmann::ordered_json l;
    l["level"] = r.spec.Label();
    l["mode"] = r.spec.open_loop ? "open" : "closed";
    if (r.spec.open_loop) {
      l["rate"] = r.spec.rate;
      l["arrivals"] = r.spec.arrivals;
      l["streams"] = r.spec.concurrency;
    } else {
      l["concurrency"] = r.spec.concurrency;
    }
    l["windows"] = r.windows;
    l["measured_windows"] = r.measured_windows;
    l["stable"] = r.stable;
    l["seconds"] = s.seconds;
    l["elapsed_s"] = r.elapsed_s;
    l["sent"] = r.sent;
    l["late"] = r.late;
    l["completed"] = s.completed;
    l["ok"] = s.ok;
    l["dropped"] = s.dropped;
    l["throughput_rps"] = s.throughput_rps;
    l["goodput_rps"] = s.goodput_rps;
    l["within_slo"] = s.within_slo;
    l["latency_ms"] = {{"p50", s.latency_ms.p50},   {"p90", s.latency_ms.p90},
                       {"p95", s.latency_ms.p95},   {"p99", s.latency_ms.p99},
                       {"mean", s.latency_ms.mean}, {"min", s.latency_ms.min},
                       {"max", s.latency_ms.max}};
    l["server_ms"] = {{"queue", s.queue_ms},
                      {"preprocess", s.preprocess_ms},
                      {"inference", s.inference_ms},
                      {"postprocess", s.postprocess_ms},
                      {"total", s.server_total_ms}};
    l["batch_size"] = s.batch_size;
    l["energy_joules_per_request"] = s.energy_joules;
    l["errors"] = nlohmann::ordered_json::object();
    for (const auto& [name, n] : s.errors) l["errors"][name] = n;
    levels.push_back(std::move(l));
  }
  j["levels"] = std::move(levels);
  return j;
}

cv::Mat LatencyThroughputPlot(const std::vector<LevelResult>& results, const std::string& title) {
  output::PlotSeries p50{"p50", {}, {}}, p90{"p90", {}, {}}, p99{"p99", {}, {}};
  for (const LevelResult& r : results) {
    const Summary& s = r.summary;
    p50.points.emplace_back(s.throughput_rps, s.latency_ms.p50);
    p50.point_labels.push_back(r.spec.Label());
    p90.points.emplace_back(s.throughput_rps, s.latency_ms.p90);
    p99.points.emplace_back(s.throughput_rps, s.latency_ms.p99);
  }
  output::PlotOptions o;
  o.title = title;
  o.x_label = "throughput (req/s)";
  o.y_label = "latency (ms)";
  return output::DrawLinePlot({p50, p90, p99}, o);
}

}  // namespace potamoi::client::bench
