#include "client/bench/stats.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace potamoi::client::bench {

void Recorder::Add(const RequestRecord& r) {
  std::lock_guard<std::mutex> lock(mu_);
  // Threads add records about in completion order, so the insertion point is almost
  // always the end; keeping the order makes a window a binary search, not a full scan.
  auto by_done = [](const RequestRecord& a, const RequestRecord& b) { return a.done < b.done; };
  records_.insert(std::upper_bound(records_.begin(), records_.end(), r, by_done), r);
}

std::vector<RequestRecord> Recorder::Between(Clock::time_point from, Clock::time_point to) const {
  std::lock_guard<std::mutex> lock(mu_);
  if (!(from < to)) return {};
  auto before = [](const RequestRecord& a, Clock::time_point t) { return a.done < t; };
  const auto first = std::lower_bound(records_.begin(), records_.end(), from, before);
  const auto last = std::lower_bound(first, records_.end(), to, before);
  return std::vector<RequestRecord>(first, last);
}

size_t Recorder::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return records_.size();
}

Percentiles ComputePercentiles(std::vector<double> v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const double pos = q / 100.0 * (v.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(pos));
    const size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (v[hi] - v[lo]) * (pos - lo);
  };
  p.p50 = at(50);
  p.p90 = at(90);
  p.p95 = at(95);
  p.p99 = at(99);
  p.min = v.front();
  p.max = v.back();
  double sum = 0;
  for (double x : v) sum += x;
  p.mean = sum / v.size();
  return p;
}

std::string StatusCodeName(int code) {
  static const char* const kNames[] = {"OK",
                                       "CANCELLED",
                                       "UNKNOWN",
                                       "INVALID_ARGUMENT",
                                       "DEADLINE_EXCEEDED",
                                       "NOT_FOUND",
                                       "ALREADY_EXISTS",
                                       "PERMISSION_DENIED",
                                       "RESOURCE_EXHAUSTED",
                                       "FAILED_PRECONDITION",
                                       "ABORTED",
                                       "OUT_OF_RANGE",
                                       "UNIMPLEMENTED",
                                       "INTERNAL",
                                       "UNAVAILABLE",
                                       "DATA_LOSS",
                                       "UNAUTHENTICATED"};
  if (code >= 0 && code < static_cast<int>(std::size(kNames))) return kNames[code];
  return absl::StrCat("CODE_", code);
}

Summary Summarize(const std::vector<RequestRecord>& records, double seconds, double slo_ms) {
  Summary s;
  s.seconds = seconds;
  std::vector<double> latencies;
  for (const RequestRecord& r : records) {
    ++s.completed;
    // A superseded stream frame is answered with dropped = true (and CANCELLED): a drop,
    // not an error.
    if (r.dropped) {
      ++s.dropped;
      continue;
    }
    if (r.status_code != 0) {
      ++s.errors[StatusCodeName(r.status_code)];
      continue;
    }
    ++s.ok;
    const double ms = r.latency_ms();
    latencies.push_back(ms);
    if (slo_ms <= 0 || ms <= slo_ms) ++s.within_slo;
    s.queue_ms += r.queue_ms;
    s.preprocess_ms += r.preprocess_ms;
    s.inference_ms += r.inference_ms;
    s.postprocess_ms += r.postprocess_ms;
    s.server_total_ms += r.total_ms;
    s.batch_size += r.batch_size;
    s.energy_joules += r.energy_joules;
  }
  const double n = static_cast<double>(latencies.size());
  if (n > 0) {
    for (double* m : {&s.queue_ms, &s.preprocess_ms, &s.inference_ms, &s.postprocess_ms,
                      &s.server_total_ms, &s.batch_size, &s.energy_joules}) {
      *m /= n;
    }
  }
  if (seconds > 0) {
    s.throughput_rps = n / seconds;
    s.goodput_rps = s.within_slo / seconds;
  }
  s.latency_ms = ComputePercentiles(std::move(latencies));
  return s;
}

bool IsStable(const std::vector<Summary>& windows, double pct, int count) {
  if (count <= 0 || static_cast<int>(windows.size()) < count) return false;
  const auto first = windows.end() - count;
  double mean_rps = 0, mean_p50 = 0;
  for (auto it = first; it != windows.end(); ++it) {
    if (it->throughput_rps <= 0) return false;  // nothing answered: not a measurement
    mean_rps += it->throughput_rps / count;
    mean_p50 += it->latency_ms.p50 / count;
  }
  const double tol = pct / 100.0;
  for (auto it = first; it != windows.end(); ++it) {
    if (std::abs(it->throughput_rps - mean_rps) > tol * mean_rps) return false;
    if (std::abs(it->latency_ms.p50 - mean_p50) > tol * mean_p50) return false;
  }
  return true;
}

absl::StatusOr<std::vector<double>> ParseSweep(const std::string& spec, double min_value) {
  auto bad = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("sweep '", spec, "': ", why));
  };
  std::vector<double> out;
  auto number = [&](absl::string_view text, double* v) {
    return absl::SimpleAtod(text, v) && std::isfinite(*v);
  };
  if (spec.find(':') != std::string::npos) {
    std::vector<std::string> parts = absl::StrSplit(spec, ':');
    double start, end, step = 1;
    if (parts.size() < 2 || parts.size() > 3 || !number(parts[0], &start) ||
        !number(parts[1], &end) || (parts.size() == 3 && !number(parts[2], &step))) {
      return bad("expected start:end[:step]");
    }
    if (step <= 0) return bad("step must be > 0");
    if (end < start) return bad("end must be >= start");
    // A small epsilon keeps 0.1-style steps from losing the end to rounding.
    for (int i = 0;; ++i) {
      const double v = start + i * step;
      if (v > end + 1e-9 * std::max(1.0, std::abs(end))) break;
      out.push_back(v);
      if (out.size() > 10000) return bad("more than 10000 levels");
    }
  } else {
    for (absl::string_view part : absl::StrSplit(spec, ',')) {
      double v;
      if (!number(part, &v)) return bad(absl::StrCat("'", part, "' is not a number"));
      out.push_back(v);
    }
  }
  for (double v : out) {
    if (v < min_value) return bad(absl::StrCat("values must be >= ", min_value));
  }
  return out;
}

absl::StatusOr<ArrivalSchedule> ArrivalSchedule::Create(const std::string& kind, double rate,
                                                        uint64_t seed) {
  if (!(rate > 0) || !std::isfinite(rate)) {
    return absl::InvalidArgumentError(absl::StrCat("rate must be > 0, got ", rate));
  }
  if (kind != "constant" && kind != "poisson") {
    return absl::InvalidArgumentError(
        absl::StrCat("arrivals: expected constant or poisson, got '", kind, "'"));
  }
  return ArrivalSchedule(kind == "poisson", rate, seed);
}

double ArrivalSchedule::Next() {
  if (poisson_) {
    t_ += gap_(rng_);
    return t_;
  }
  // i / rate rather than a running sum, so rounding does not drift over long runs.
  return static_cast<double>(index_++) / rate_;
}

}  // namespace potamoi::client::bench
