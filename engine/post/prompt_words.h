// The words of a prompt as the prompt checks read them (radar_check.h, position_check.h):
// lower-case ASCII words and numbers, everything else a separator, and the few matchers
// both checks' phrase rules are written with.
#pragma once

#include <algorithm>
#include <array>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace potamoi::engine::post {

struct PromptToken {
  std::string word;  // lower-case ASCII letters (and '/' inside, as in "m/s"); empty for numbers
  float value = -1;  // >= 0 for a number
  bool number() const { return value >= 0; }
};
using PromptTokens = std::vector<PromptToken>;
using Words = std::initializer_list<std::string_view>;

// Numbers ("30", "2.5") and words; everything else separates. "30m" is "30", "m".
PromptTokens LexPrompt(std::string_view prompt);

bool WordIs(const PromptTokens& t, size_t i, std::string_view w);
// t[i, i + words.size()) spells `words`.
bool WordsAt(const PromptTokens& t, size_t i, Words words);
// t[end - words.size(), end) spells `words`.
bool WordsBefore(const PromptTokens& t, size_t end, Words words);
// One of `options` ends at `end`.
template <size_t N>
bool AnyBefore(const PromptTokens& t, size_t end, const std::array<Words, N>& options) {
  return std::any_of(options.begin(), options.end(),
                     [&](Words w) { return WordsBefore(t, end, w); });
}
// "two" or "2" -> 2 (1..100; words up to "ten"); anything else 0.
int CountWord(const PromptToken& t);
// A noun the checks know a target by: +1 singular ("boat"), -1 plural ("boats"), 0 other.
int TargetNounNumber(std::string_view w);

}  // namespace potamoi::engine::post
