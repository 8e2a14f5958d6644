// String helpers over std::string_view. Debian's Abseil is built with its own
// absl::string_view (ABSL_OPTION_USE_STD_STRING_VIEW 0), so absl::StrCat / StrSplit do not
// accept std::string_view; these small equivalents do.
#pragma once

#include <concepts>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "absl/strings/string_view.h"

namespace potamoi::data::internal {

inline std::string_view Piece(std::string_view s) { return s; }
inline std::string_view Piece(const char* s) { return s; }
inline std::string_view Piece(const std::string& s) { return s; }
inline std::string_view Piece(absl::string_view s) { return {s.data(), s.size()}; }
inline std::string_view Piece(char c) = delete;  // ambiguous intent: use a string
template <std::integral T>
requires(!std::same_as<T, char> && !std::same_as<T, bool>) std::string Piece(T v) {
  return std::to_string(v);
}

template <typename... Args>
void Append(std::string* out, const Args&... args) {
  (out->append(Piece(args)), ...);
}

template <typename... Args>
std::string Cat(const Args&... args) {
  std::string out;
  Append(&out, args...);
  return out;
}

// Splits at every `sep`, keeping empty pieces ("a,,b" -> "a", "", "b").
inline std::vector<std::string_view> Split(std::string_view s, char sep) {
  std::vector<std::string_view> out;
  size_t start = 0;
  while (true) {
    const size_t end = s.find(sep, start);
    if (end == std::string_view::npos) {
      out.push_back(s.substr(start));
      return out;
    }
    out.push_back(s.substr(start, end - start));
    start = end + 1;
  }
}

inline bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

inline std::string_view Strip(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

// Splits on runs of whitespace, dropping empty pieces.
inline std::vector<std::string_view> SplitWhitespace(std::string_view s) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && IsSpace(s[i])) ++i;
    const size_t start = i;
    while (i < s.size() && !IsSpace(s[i])) ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

}  // namespace potamoi::data::internal
