#include "engine/base/json_excerpt.h"

#include <algorithm>

namespace potamoi::engine {

std::string JsonExcerpt(const nlohmann::json& value, size_t max_chars) {
  const bool flat = !value.is_structured() ||
                    std::none_of(value.begin(), value.end(),
                                 [](const nlohmann::json& v) { return v.is_structured(); });
  if (!flat) {
    return std::string(value.is_array() ? "a list of " : "an object of ") +
           std::to_string(value.size()) + (value.is_array() ? " entries" : " keys") + ", nested";
  }
  std::string s = value.dump();
  if (s.size() > max_chars) s = s.substr(0, max_chars) + "...";
  return s;
}

}  // namespace potamoi::engine
