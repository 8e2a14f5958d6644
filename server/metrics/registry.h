// A small Prometheus client: counters, gauges and histograms in labelled families, kept
// in a Registry and collected into plain MetricFamily values for the text serializer.
// The API mirrors prometheus-cpp (jupp0r/prometheus-cpp) so this file can be swapped
// for it later without touching the call sites:
//
//   auto registry = std::make_shared<Registry>();
//   Family<Counter>& requests = BuildCounter()
//       .Name("potamoi_requests_total").Help("Requests answered.").Register(*registry);
//   Counter& ok = requests.Add({{"method", "Ground"}, {"code", "OK"}});
//   ok.Increment();
//   Histogram& h = BuildHistogram().Name("x_seconds").Help("...").Register(*registry)
//       .Add({}, Histogram::BucketBoundaries{0.001, 0.01, 0.1});
//   h.Observe(0.004);
//
// Differences from prometheus-cpp: no summaries, no Info type, and no exceptions: a
// malformed name or a clash of families is a programmer error and aborts with a message.
//
// Thread-safety: everything is thread-safe. Counter/Gauge/Histogram updates are lock-free
// (relaxed atomics); Family::Add takes the family's mutex, so hot paths should keep the
// returned reference (it stays valid until Remove or the family's destruction).
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace potamoi::server::metrics {

using Labels = std::map<std::string, std::string>;

// ---------------------------------------------------------------------------------------
// Collected data (prometheus-cpp: client_metric.h, metric_family.h)

enum class MetricType { Counter, Gauge, Histogram };

struct ClientMetric {
  struct Label {
    std::string name, value;
  };
  std::vector<Label> label;  // sorted by name
  struct Counter {
    double value = 0;
  } counter;
  struct Gauge {
    double value = 0;
  } gauge;
  struct Bucket {
    uint64_t cumulative_count = 0;
    double upper_bound = 0;  // +infinity for the last bucket
  };
  struct Histogram {
    uint64_t sample_count = 0;
    double sample_sum = 0;
    std::vector<Bucket> bucket;
  } histogram;
};

struct MetricFamily {
  std::string name, help;
  MetricType type = MetricType::Counter;
  std::vector<ClientMetric> metric;
};

// Anything the exposer can scrape.
class Collectable {
 public:
  virtual ~Collectable() = default;
  virtual std::vector<MetricFamily> Collect() const = 0;
};

// ---------------------------------------------------------------------------------------
// Metric types

// Monotonic. Increment by a negative amount is ignored.
class Counter {
 public:
  static constexpr MetricType metric_type = MetricType::Counter;
  Counter() = default;
  void Increment(double value = 1.0);
  double Value() const { return value_.load(std::memory_order_relaxed); }
  ClientMetric Collect() const;

 private:
  std::atomic<double> value_{0};
};

class Gauge {
 public:
  static constexpr MetricType metric_type = MetricType::Gauge;
  Gauge() = default;
  explicit Gauge(double value) : value_(value) {}
  void Increment(double value = 1.0);
  void Decrement(double value = 1.0) { Increment(-value); }
  void Set(double value) { value_.store(value, std::memory_order_relaxed); }
  void SetToCurrentTime();  // UNIX seconds
  double Value() const { return value_.load(std::memory_order_relaxed); }
  ClientMetric Collect() const;

 private:
  std::atomic<double> value_{0};
};

// Buckets are upper bounds ("le"), strictly increasing; +Inf is implicit. Observe is a
// binary search and two relaxed atomic adds. A scrape racing with Observe may see the
// sum and the bucket counts one observation apart; each value is itself exact.
class Histogram {
 public:
  static constexpr MetricType metric_type = MetricType::Histogram;
  using BucketBoundaries = std::vector<double>;
  explicit Histogram(const BucketBoundaries& buckets);
  void Observe(double value);
  ClientMetric Collect() const;
  const BucketBoundaries& boundaries() const { return bounds_; }

 private:
  BucketBoundaries bounds_;
  std::unique_ptr<std::atomic<uint64_t>[]> counts_;  // [bounds_.size() + 1], not cumulative
  std::atomic<double> sum_{0};
};

// ---------------------------------------------------------------------------------------
// Families and the registry

class FamilyBase {
 public:
  virtual ~FamilyBase() = default;
  virtual MetricFamily Collect() const = 0;
  virtual MetricType type() const = 0;
  virtual const std::string& name() const = 0;
};

template <typename T>
class Family final : public FamilyBase {
 public:
  // `constant_labels` are added to every member.
  Family(std::string name, std::string help, Labels constant_labels);

  // The member with these labels, created from `args` if new (a histogram's buckets:
  // an existing member keeps its own). Aborts on an invalid label name.
  template <typename... Args>
  T& Add(const Labels& labels, Args&&... args);
  // Removes a member; the reference becomes invalid. Unknown pointers are ignored.
  void Remove(T* metric);
  bool Has(const Labels& labels) const;

  MetricFamily Collect() const override;
  MetricType type() const override { return T::metric_type; }
  const std::string& name() const override { return name_; }
  const std::string& help() const { return help_; }

 private:
  const std::string name_, help_;
  const Labels constant_labels_;
  mutable absl::Mutex mu_;
  std::map<Labels, std::unique_ptr<T>> metrics_ ABSL_GUARDED_BY(mu_);
};

class Registry final : public Collectable {
 public:
  Registry() = default;
  // Creates (or returns the existing) family of this name and type. Aborts on an
  // invalid name, or when the name is taken by a family of another type.
  template <typename T>
  Family<T>& Add(const std::string& name, const std::string& help, const Labels& labels);
  // Families in registration order.
  std::vector<MetricFamily> Collect() const override;

 private:
  mutable absl::Mutex mu_;
  std::vector<std::unique_ptr<FamilyBase>> families_ ABSL_GUARDED_BY(mu_);
};

namespace detail {

template <typename T>
class Builder {
 public:
  Builder& Name(const std::string& name) {
    name_ = name;
    return *this;
  }
  Builder& Help(const std::string& help) {
    help_ = help;
    return *this;
  }
  Builder& Labels(const metrics::Labels& labels) {
    labels_ = labels;
    return *this;
  }
  Family<T>& Register(Registry& registry) { return registry.Add<T>(name_, help_, labels_); }

 private:
  std::string name_, help_;
  metrics::Labels labels_;
};

[[noreturn]] void Die(const std::string& message);
// Aborts with `what` unless `name` is a valid metric (or, with label = true, label) name.
void CheckName(const std::string& name, bool label, const char* what);
ClientMetric WithLabels(ClientMetric metric, const Labels& constant, const Labels& own);

}  // namespace detail

inline detail::Builder<Counter> BuildCounter() { return {}; }
inline detail::Builder<Gauge> BuildGauge() { return {}; }
inline detail::Builder<Histogram> BuildHistogram() { return {}; }

// ---------------------------------------------------------------------------------------
// Template definitions

template <typename T>
Family<T>::Family(std::string name, std::string help, Labels constant_labels)
    : name_(std::move(name)), help_(std::move(help)), constant_labels_(std::move(constant_labels)) {
  for (const auto& [k, v] : constant_labels_) detail::CheckName(k, true, name_.c_str());
}

template <typename T>
template <typename... Args>
T& Family<T>::Add(const Labels& labels, Args&&... args) {
  absl::MutexLock lock(&mu_);
  auto it = metrics_.find(labels);
  if (it != metrics_.end()) return *it->second;
  for (const auto& [k, v] : labels) detail::CheckName(k, true, name_.c_str());
  auto inserted = metrics_.emplace(labels, std::make_unique<T>(std::forward<Args>(args)...));
  return *inserted.first->second;
}

template <typename T>
void Family<T>::Remove(T* metric) {
  absl::MutexLock lock(&mu_);
  for (auto it = metrics_.begin(); it != metrics_.end(); ++it) {
    if (it->second.get() == metric) {
      metrics_.erase(it);
      return;
    }
  }
}

template <typename T>
bool Family<T>::Has(const Labels& labels) const {
  absl::MutexLock lock(&mu_);
  return metrics_.count(labels) > 0;
}

template <typename T>
MetricFamily Family<T>::Collect() const {
  MetricFamily family{name_, help_, T::metric_type, {}};
  absl::MutexLock lock(&mu_);
  family.metric.reserve(metrics_.size());
  for (const auto& [labels, metric] : metrics_) {
    family.metric.push_back(detail::WithLabels(metric->Collect(), constant_labels_, labels));
  }
  return family;
}

template <typename T>
Family<T>& Registry::Add(const std::string& name, const std::string& help, const Labels& labels) {
  detail::CheckName(name, false, "metric family");
  absl::MutexLock lock(&mu_);
  for (auto& f : families_) {
    if (f->name() != name) continue;
    if (f->type() != T::metric_type) detail::Die("metric family '" + name + "' redefined");
    return static_cast<Family<T>&>(*f);
  }
  families_.push_back(std::make_unique<Family<T>>(name, help, labels));
  return static_cast<Family<T>&>(*families_.back());
}

}  // namespace potamoi::server::metrics
