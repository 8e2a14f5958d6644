#include "server/metrics/registry.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace potamoi::server::metrics {
namespace {

void AtomicAdd(std::atomic<double>& target, double value) {
  target.fetch_add(value, std::memory_order_relaxed);
}

}  // namespace

void Counter::Increment(double value) {
  if (!(value >= 0)) return;  // also drops NaN
  AtomicAdd(value_, value);
}

ClientMetric Counter::Collect() const {
  ClientMetric m;
  m.counter.value = Value();
  return m;
}

void Gauge::Increment(double value) { AtomicAdd(value_, value); }

void Gauge::SetToCurrentTime() { Set(absl::ToDoubleSeconds(absl::Now() - absl::UnixEpoch())); }

ClientMetric Gauge::Collect() const {
  ClientMetric m;
  m.gauge.value = Value();
  return m;
}

Histogram::Histogram(const BucketBoundaries& buckets)
    : bounds_(buckets), counts_(new std::atomic<uint64_t>[buckets.size() + 1]) {
  if (!std::is_sorted(bounds_.begin(), bounds_.end()) ||
      std::adjacent_find(bounds_.begin(), bounds_.end()) != bounds_.end()) {
    std::fprintf(stderr, "metrics: histogram buckets must be strictly increasing\n");
    std::abort();
  }
  for (size_t i = 0; i <= bounds_.size(); ++i) counts_[i].store(0, std::memory_order_relaxed);
}

void Histogram::Observe(double value) {
  // Bucket i counts values in (bounds_[i-1], bounds_[i]]; the last one is (.., +Inf).
  const size_t i = std::lower_bound(bounds_.begin(), bounds_.end(), value) - bounds_.begin();
  counts_[i].fetch_add(1, std::memory_order_relaxed);
  AtomicAdd(sum_, value);
}

ClientMetric Histogram::Collect() const {
  ClientMetric m;
  uint64_t cumulative = 0;
  m.histogram.bucket.reserve(bounds_.size() + 1);
  for (size_t i = 0; i <= bounds_.size(); ++i) {
    cumulative += counts_[i].load(std::memory_order_relaxed);
    const double bound = i < bounds_.size() ? bounds_[i] : std::numeric_limits<double>::infinity();
    m.histogram.bucket.push_back({cumulative, bound});
  }
  m.histogram.sample_count = cumulative;
  m.histogram.sample_sum = sum_.load(std::memory_order_relaxed);
  return m;
}

std::vector<MetricFamily> Registry::Collect() const {
  absl::MutexLock lock(&mu_);
  std::vector<MetricFamily> out;
  out.reserve(families_.size());
  for (const auto& f : families_) out.push_back(f->Collect());
  return out;
}

namespace detail {

void Die(const std::string& message) {
  std::fprintf(stderr, "metrics: %s\n", message.c_str());
  std::abort();
}

void CheckName(const std::string& name, bool label, const char* what) {
  bool ok = !name.empty();
  for (size_t i = 0; ok && i < name.size(); ++i) {
    const char c = name[i];
    const bool alpha =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || (!label && c == ':');
    ok = alpha || (i > 0 && c >= '0' && c <= '9');
  }
  if (label && name.rfind("__", 0) == 0) ok = false;  // reserved
  if (label && name == "le") ok = false;              // histograms own it
  if (!ok) {
    Die(std::string("invalid ") + (label ? "label" : "metric") + " name '" + name + "' in " + what);
  }
}

ClientMetric WithLabels(ClientMetric metric, const Labels& constant, const Labels& own) {
  Labels all = constant;
  for (const auto& [k, v] : own) all[k] = v;
  metric.label.reserve(all.size());
  for (const auto& [k, v] : all) metric.label.push_back({k, v});
  return metric;
}

}  // namespace detail
}  // namespace potamoi::server::metrics
