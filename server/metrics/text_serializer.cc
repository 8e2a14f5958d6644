#include "server/metrics/text_serializer.h"

#include <charconv>
#include <cmath>

namespace potamoi::server::metrics {
namespace {

std::string EscapeHelp(const std::string& help) {
  std::string out;
  out.reserve(help.size());
  for (char c : help) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

const char* TypeName(MetricType type) {
  switch (type) {
    case MetricType::Counter:
      return "counter";
    case MetricType::Gauge:
      return "gauge";
    case MetricType::Histogram:
      return "histogram";
  }
  return "untyped";
}

// name{a="x",b="y"[,extra_name="extra_value"]} value
void WriteSample(std::string& out, const std::string& name, const ClientMetric& m, double value,
                 const char* extra_name = nullptr, const std::string& extra_value = {}) {
  out += name;
  if (!m.label.empty() || extra_name != nullptr) {
    out += '{';
    bool first = true;
    for (const auto& l : m.label) {
      if (!first) out += ',';
      first = false;
      out += l.name;
      out += "=\"";
      out += EscapeLabelValue(l.value);
      out += '"';
    }
    if (extra_name != nullptr) {
      if (!first) out += ',';
      out += extra_name;
      out += "=\"";
      out += extra_value;
      out += '"';
    }
    out += '}';
  }
  out += ' ';
  out += FormatDouble(value);
  out += '\n';
}

}  // namespace

std::string FormatDouble(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "+Inf" : "-Inf";
  char buf[64];
  auto result = std::to_chars(buf, buf + sizeof(buf), value, std::chars_format::general);
  return std::string(buf, result.ptr);
}

std::string EscapeLabelValue(const std::string& value) {
  std::string out;
  out.reserve(value.size());
  for (char c : value) {
    switch (c) {
      case '\\':
        out += "\\\\";
        break;
      case '"':
        out += "\\\"";
        break;
      case '\n':
        out += "\\n";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string TextSerializer::Serialize(const std::vector<MetricFamily>& families) const {
  std::string out;
  for (const MetricFamily& f : families) {
    out += "# HELP " + f.name + " " + EscapeHelp(f.help) + "\n";
    out += "# TYPE " + f.name + " " + TypeName(f.type) + "\n";
    for (const ClientMetric& m : f.metric) {
      switch (f.type) {
        case MetricType::Counter:
          WriteSample(out, f.name, m, m.counter.value);
          break;
        case MetricType::Gauge:
          WriteSample(out, f.name, m, m.gauge.value);
          break;
        case MetricType::Histogram:
          for (const auto& b : m.histogram.bucket) {
            WriteSample(out, f.name + "_bucket", m, static_cast<double>(b.cumulative_count), "le",
                        FormatDouble(b.upper_bound));
          }
          WriteSample(out, f.name + "_sum", m, m.histogram.sample_sum);
          WriteSample(out, f.name + "_count", m, static_cast<double>(m.histogram.sample_count));
          break;
      }
    }
  }
  return out;
}

}  // namespace potamoi::server::metrics
