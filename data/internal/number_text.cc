#include "data/internal/number_text.h"

#include <charconv>
#include <cmath>
#include <system_error>

namespace potamoi::data::internal {
namespace {

template <typename T>
std::string FormatShortest(T v) {
  char buf[64];
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

template <typename T>
std::optional<T> ParseFinite(std::string_view s) {
  if (!s.empty() && s.front() == '+') {
    s.remove_prefix(1);
    if (!s.empty() && s.front() == '-') return std::nullopt;
  }
  if (s.empty()) return std::nullopt;
  T v{};
  const std::from_chars_result r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v)) {
    return std::nullopt;
  }
  return v;
}

}  // namespace

std::string FormatDouble(double v) { return FormatShortest(v); }
std::string FormatFloat(float v) { return FormatShortest(v); }

double FloatAsShortDouble(float v) {
  if (!std::isfinite(v)) return static_cast<double>(v);
  const double d = ParseDouble(FormatFloat(v)).value_or(static_cast<double>(v));
  // Guard against double rounding: the exact value always converts back.
  return static_cast<float>(d) == v ? d : static_cast<double>(v);
}

std::optional<double> ParseDouble(std::string_view s) { return ParseFinite<double>(s); }
std::optional<float> ParseFloat(std::string_view s) { return ParseFinite<float>(s); }

}  // namespace potamoi::data::internal
