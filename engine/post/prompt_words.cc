#include "engine/post/prompt_words.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>

namespace potamoi::engine::post {
namespace {

bool IsDigit(char c) { return c >= '0' && c <= '9'; }
bool IsAlpha(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }
char Lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

}  // namespace

PromptTokens LexPrompt(std::string_view s) {
  PromptTokens tokens;
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    const char c = s[i];
    size_t j = i + 1;
    if (IsDigit(c)) {
      bool dot = false;  // one decimal point: "1.5.5" is "1.5", "5"
      while (j < n && (IsDigit(s[j]) || (s[j] == '.' && !dot && j + 1 < n && IsDigit(s[j + 1])))) {
        dot |= s[j] == '.';
        ++j;
      }
      PromptToken t;
      const bool parsed = std::from_chars(s.data() + i, s.data() + j, t.value).ec == std::errc();
      if (parsed && std::isfinite(t.value)) tokens.push_back(std::move(t));  // else a separator
    } else if (IsAlpha(c)) {
      while (j < n && (IsAlpha(s[j]) || (s[j] == '/' && j + 1 < n && IsAlpha(s[j + 1])))) ++j;
      PromptToken t;
      for (size_t k = i; k < j; ++k) t.word += Lower(s[k]);
      tokens.push_back(std::move(t));
    }
    i = j;
  }
  return tokens;
}

bool WordIs(const PromptTokens& t, size_t i, std::string_view w) {
  return i < t.size() && t[i].word == w;
}

bool WordsAt(const PromptTokens& t, size_t i, Words words) {
  if (i + words.size() > t.size()) return false;
  for (std::string_view w : words) {
    if (t[i++].word != w) return false;
  }
  return true;
}

bool WordsBefore(const PromptTokens& t, size_t end, Words words) {
  return end >= words.size() && WordsAt(t, end - words.size(), words);
}

int CountWord(const PromptToken& t) {
  if (t.number()) {
    return t.value >= 1 && t.value <= 100 && t.value == std::floor(t.value)
               ? static_cast<int>(t.value)
               : 0;
  }
  static constexpr std::array<std::string_view, 10> kWords = {
      "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten"};
  const auto it = std::find(kWords.begin(), kWords.end(), t.word);
  return it == kWords.end() ? 0 : static_cast<int>(it - kWords.begin()) + 1;
}

int TargetNounNumber(std::string_view w) {
  static constexpr std::array<std::string_view, 30> kSingular = {
      "boat",  "ship",   "vessel",  "buoy",   "kayak",     "canoe",     "sailor",  "person",
      "pier",  "pillar", "column",  "barge",  "freighter", "motorboat", "dinghy",  "ferry",
      "yacht", "tug",    "tugboat", "raft",   "boater",    "member",    "swimmer", "piece",
      "bit",   "bottle", "target",  "object", "man",       "woman"};
  static constexpr std::array<std::string_view, 30> kPlural = {
      "boats",  "ships",   "vessels",  "buoys",   "kayaks",     "canoes",     "sailors",  "people",
      "piers",  "pillars", "columns",  "barges",  "freighters", "motorboats", "dinghies", "ferries",
      "yachts", "tugs",    "tugboats", "rafts",   "boaters",    "members",    "swimmers", "pieces",
      "bits",   "bottles", "targets",  "objects", "men",        "women"};
  if (std::find(kSingular.begin(), kSingular.end(), w) != kSingular.end()) return 1;
  if (std::find(kPlural.begin(), kPlural.end(), w) != kPlural.end()) return -1;
  return 0;
}

}  // namespace potamoi::engine::post
