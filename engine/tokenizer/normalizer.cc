#include "engine/tokenizer/normalizer.h"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace potamoi::engine::tokenizer {
namespace {

struct CodeRange {
  char32_t first, last;
};
struct FoldEntry {
  char32_t cp;
  uint32_t offset;
  uint32_t length;
};

#include "engine/tokenizer/unicode_tables.inc"

template <size_t N>
bool InRanges(const CodeRange (&ranges)[N], char32_t cp) {
  auto it = std::upper_bound(std::begin(ranges), std::end(ranges), cp,
                             [](char32_t c, const CodeRange& r) { return c < r.first; });
  return it != std::begin(ranges) && cp <= std::prev(it)->last;
}

bool IsSpace(char32_t cp) {
  if (cp < 0x80) return cp == ' ' || (cp >= 0x09 && cp <= 0x0D) || (cp >= 0x1C && cp <= 0x1F);
  return InRanges(kSpaceRanges, cp);
}

// Step 3-4 for one code point: NFKD, drop combining marks, lowercase.
void AppendFolded(char32_t cp, std::string* out) {
  if (cp < 0x80) {
    out->push_back(cp >= 'A' && cp <= 'Z' ? static_cast<char>(cp + 32) : static_cast<char>(cp));
    return;
  }
  // Hangul syllables decompose algorithmically into conjoining jamo (no case, ccc 0).
  constexpr char32_t kSBase = 0xAC00, kLBase = 0x1100, kVBase = 0x1161, kTBase = 0x11A7;
  constexpr char32_t kVCount = 21, kTCount = 28, kSCount = 11172;
  if (cp >= kSBase && cp < kSBase + kSCount) {
    const char32_t s = cp - kSBase;
    AppendUtf8(kLBase + s / (kVCount * kTCount), out);
    AppendUtf8(kVBase + (s % (kVCount * kTCount)) / kTCount, out);
    if (s % kTCount != 0) AppendUtf8(kTBase + s % kTCount, out);
    return;
  }
  auto it = std::lower_bound(std::begin(kFoldIndex), std::end(kFoldIndex), cp,
                             [](const FoldEntry& e, char32_t c) { return e.cp < c; });
  if (it == std::end(kFoldIndex) || it->cp != cp) {
    AppendUtf8(cp, out);
    return;
  }
  for (uint32_t i = 0; i < it->length; ++i) AppendUtf8(kFoldData[it->offset + i], out);
}

}  // namespace

bool DecodeUtf8(std::string_view text, size_t* pos, char32_t* cp) {
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(text[i]); };
  size_t i = *pos;
  const unsigned char b0 = byte(i);
  int n = 0;
  char32_t c = 0, min = 0;
  if (b0 < 0x80) {
    *cp = b0;
    *pos = i + 1;
    return true;
  } else if ((b0 & 0xE0) == 0xC0) {
    n = 1, c = b0 & 0x1F, min = 0x80;
  } else if ((b0 & 0xF0) == 0xE0) {
    n = 2, c = b0 & 0x0F, min = 0x800;
  } else if ((b0 & 0xF8) == 0xF0) {
    n = 3, c = b0 & 0x07, min = 0x10000;
  } else {
    return false;
  }
  if (i + n >= text.size()) return false;  // truncated sequence
  for (int k = 1; k <= n; ++k) {
    const unsigned char b = byte(i + k);
    if ((b & 0xC0) != 0x80) return false;
    c = (c << 6) | (b & 0x3F);
  }
  if (c < min || c > 0x10FFFF || (c >= 0xD800 && c <= 0xDFFF)) return false;
  *cp = c;
  *pos = i + n + 1;
  return true;
}

void AppendUtf8(char32_t cp, std::string* out) {
  if (cp < 0x80) {
    out->push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out->push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

bool IsUnicodeDigit(char32_t cp) {
  if (cp < 0x80) return cp >= '0' && cp <= '9';
  return InRanges(kDigitRanges, cp);
}

const char* UnicodeTablesVersion() { return kUnicodeVersion; }

bool NormalizeAlbertText(std::string_view text, std::string* out) {
  // Step 1: decode, splitting into words on Unicode whitespace.
  std::u32string collapsed;
  collapsed.reserve(text.size());
  bool pending_space = false;
  for (size_t pos = 0; pos < text.size();) {
    char32_t cp;
    if (!DecodeUtf8(text, &pos, &cp)) return false;
    if (IsSpace(cp)) {
      pending_space = !collapsed.empty();
      continue;
    }
    if (pending_space) collapsed.push_back(U' ');
    pending_space = false;
    collapsed.push_back(cp);
  }
  // Step 2: left-to-right, non-overlapping, "``" first over the whole string, then "''".
  std::u32string quoted;
  quoted.reserve(collapsed.size());
  for (const char32_t* pair : {U"``", U"''"}) {
    quoted.clear();
    for (size_t i = 0; i < collapsed.size(); ++i) {
      if (i + 1 < collapsed.size() && collapsed[i] == pair[0] && collapsed[i + 1] == pair[1]) {
        quoted.push_back(U'"');
        ++i;
      } else {
        quoted.push_back(collapsed[i]);
      }
    }
    collapsed.swap(quoted);
  }
  // Steps 3-4.
  out->clear();
  out->reserve(collapsed.size() + 8);
  for (char32_t cp : collapsed) AppendFolded(cp, out);
  return true;
}

}  // namespace potamoi::engine::tokenizer
