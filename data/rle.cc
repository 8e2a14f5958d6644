#include "data/rle.h"

#include <algorithm>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace potamoi::data {
namespace {

// Foreground intervals [begin, end) of the column-major flattened mask.
using Interval = std::pair<uint64_t, uint64_t>;

std::vector<Interval> ForegroundIntervals(const RleMask& rle) {
  std::vector<Interval> out;
  uint64_t pos = 0;
  for (size_t i = 0; i < rle.counts.size(); ++i) {
    const uint64_t end = pos + rle.counts[i];
    if (i % 2 == 1 && end > pos) {
      if (!out.empty() && out.back().second == pos) {
        out.back().second = end;  // a zero-length background run joins two runs
      } else {
        out.emplace_back(pos, end);
      }
    }
    pos = end;
  }
  return out;
}

// Rebuilds counts from sorted, disjoint, non-touching intervals within [0, total).
std::vector<uint32_t> CountsFromIntervals(const std::vector<Interval>& intervals, uint64_t total) {
  std::vector<uint32_t> counts;
  uint64_t pos = 0;
  for (const auto& [begin, end] : intervals) {
    counts.push_back(static_cast<uint32_t>(begin - pos));
    counts.push_back(static_cast<uint32_t>(end - begin));
    pos = end;
  }
  if (pos < total || counts.empty()) counts.push_back(static_cast<uint32_t>(total - pos));
  return counts;
}

uint64_t NumPixels(const RleMask& rle) {
  return static_cast<uint64_t>(std::max(rle.height, 0)) *
         static_cast<uint64_t>(std::max(rle.width, 0));
}

}  // namespace

uint64_t RleMask::Area() const {
  uint64_t area = 0;
  for (size_t i = 1; i < counts.size(); i += 2) area += counts[i];
  return area;
}

RleMask EncodeMask(const uint8_t* row_major, int height, int width) {
  RleMask rle;
  rle.height = height;
  rle.width = width;
  bool current = false;  // runs start with background
  uint32_t run = 0;
  for (int x = 0; x < width; ++x) {
    for (int y = 0; y < height; ++y) {
      const bool fg = row_major[static_cast<size_t>(y) * width + x] != 0;
      if (fg != current) {
        rle.counts.push_back(run);
        run = 0;
        current = fg;
      }
      ++run;
    }
  }
  rle.counts.push_back(run);
  return rle;
}

RleMask EmptyMask(int height, int width) {
  RleMask rle;
  rle.height = height;
  rle.width = width;
  rle.counts = {static_cast<uint32_t>(NumPixels(rle))};
  return rle;
}

std::vector<uint8_t> DecodeMask(const RleMask& rle) {
  const int h = std::max(rle.height, 0), w = std::max(rle.width, 0);
  std::vector<uint8_t> mask(static_cast<size_t>(h) * w, 0);
  const uint64_t total = NumPixels(rle);
  for (const auto& [begin, end] : ForegroundIntervals(rle)) {
    for (uint64_t i = begin; i < std::min(end, total); ++i) {
      const uint64_t x = i / h, y = i % h;  // column-major index
      mask[y * w + x] = 1;
    }
  }
  return mask;
}

std::string CompressCounts(const std::vector<uint32_t>& counts) {
  std::string out;
  for (size_t i = 0; i < counts.size(); ++i) {
    int64_t x = counts[i];
    if (i > 2) x -= counts[i - 2];
    bool more = true;
    while (more) {
      char c = static_cast<char>(x & 0x1f);
      x >>= 5;  // arithmetic shift (C++20)
      more = (c & 0x10) ? x != -1 : x != 0;
      if (more) c |= 0x20;
      out.push_back(static_cast<char>(c + 48));
    }
  }
  return out;
}

absl::StatusOr<std::vector<uint32_t>> DecompressCounts(std::string_view text) {
  // A count is < 2^32 and a delta needs 33 bits plus sign: at most 7 chunks of 5 bits.
  constexpr int kMaxChunks = 7;
  std::vector<uint32_t> counts;
  size_t p = 0;
  while (p < text.size()) {
    const size_t start = p;
    uint64_t bits = 0;
    int k = 0;
    bool more = true;
    while (more) {
      if (p >= text.size()) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "RLE counts string: truncated value at position %d (count %d starts at %d, "
            "last chunk has the continuation bit)",
            p, counts.size(), start));
      }
      const unsigned char ch = static_cast<unsigned char>(text[p]);
      if (ch < 48 || ch > 48 + 63) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "RLE counts string: invalid character 0x%02x at position %d (expected '0'..'o')", ch,
            p));
      }
      if (k == kMaxChunks) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "RLE counts string: value starting at position %d is longer than %d chunks", start,
            kMaxChunks));
      }
      const uint64_t c = ch - 48;
      bits |= (c & 0x1f) << (5 * k);
      more = (c & 0x20) != 0;
      ++p;
      ++k;
      if (!more && (c & 0x10)) bits |= ~uint64_t{0} << (5 * k);  // sign-extend
    }
    int64_t x = static_cast<int64_t>(bits);
    if (counts.size() > 2) x += counts[counts.size() - 2];
    if (x < 0 || x > std::numeric_limits<uint32_t>::max()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "RLE counts string: count %d at position %d decodes to %d, outside [0, 2^32)",
          counts.size(), start, x));
    }
    counts.push_back(static_cast<uint32_t>(x));
  }
  return counts;
}

absl::Status Validate(const RleMask& rle) {
  if (rle.height < 0 || rle.width < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("RLE size must be non-negative, got [", rle.height, ", ", rle.width, "]"));
  }
  uint64_t sum = 0;
  for (uint32_t c : rle.counts) sum += c;
  const uint64_t total = NumPixels(rle);
  if (sum != total) {
    return absl::InvalidArgumentError(absl::StrCat("RLE counts sum to ", sum, ", expected ", total,
                                                   " (", rle.height, " x ", rle.width, ") over ",
                                                   rle.counts.size(), " runs"));
  }
  return absl::OkStatus();
}

RleMask Union(const std::vector<RleMask>& masks) {
  if (masks.empty()) return RleMask{};
  RleMask out;
  out.height = masks.front().height;
  out.width = masks.front().width;
  const uint64_t total = NumPixels(out);
  std::vector<Interval> all;
  for (const RleMask& m : masks) {
    if (m.height != out.height || m.width != out.width) continue;
    for (const Interval& iv : ForegroundIntervals(m)) {
      if (iv.first < total) all.emplace_back(iv.first, std::min(iv.second, total));
    }
  }
  std::sort(all.begin(), all.end());
  std::vector<Interval> merged;
  for (const Interval& iv : all) {
    if (!merged.empty() && iv.first <= merged.back().second) {
      merged.back().second = std::max(merged.back().second, iv.second);
    } else {
      merged.push_back(iv);
    }
  }
  out.counts = CountsFromIntervals(merged, total);
  return out;
}

uint64_t IntersectionArea(const RleMask& a, const RleMask& b) {
  if (a.height != b.height || a.width != b.width) return 0;
  const std::vector<Interval> ia = ForegroundIntervals(a), ib = ForegroundIntervals(b);
  uint64_t area = 0;
  size_t i = 0, j = 0;
  while (i < ia.size() && j < ib.size()) {
    const uint64_t lo = std::max(ia[i].first, ib[j].first);
    const uint64_t hi = std::min(ia[i].second, ib[j].second);
    if (hi > lo) area += hi - lo;
    if (ia[i].second < ib[j].second) {
      ++i;
    } else {
      ++j;
    }
  }
  return area;
}

double Iou(const RleMask& a, const RleMask& b) {
  if (a.height != b.height || a.width != b.width) return 0.0;
  const uint64_t inter = IntersectionArea(a, b);
  const uint64_t uni = a.Area() + b.Area() - inter;
  return uni == 0 ? 0.0 : static_cast<double>(inter) / static_cast<double>(uni);
}

std::array<float, 4> BoundingBox(const RleMask& rle) {
  const uint64_t h = static_cast<uint64_t>(std::max(rle.height, 0));
  const std::vector<Interval> fg = ForegroundIntervals(rle);
  if (fg.empty() || h == 0) return {0, 0, 0, 0};
  uint64_t x_min = std::numeric_limits<uint64_t>::max(), x_max = 0;
  uint64_t y_min = std::numeric_limits<uint64_t>::max(), y_max = 0;
  for (const auto& [begin, end] : fg) {
    const uint64_t xs = begin / h, ys = begin % h;
    const uint64_t xe = (end - 1) / h, ye = (end - 1) % h;
    x_min = std::min(x_min, xs);
    x_max = std::max(x_max, xe);
    if (xs != xe) {  // the run wraps into the next column: it touches rows 0 and h-1
      y_min = 0;
      y_max = h - 1;
    } else {
      y_min = std::min(y_min, ys);
      y_max = std::max(y_max, ye);
    }
  }
  return {static_cast<float>(x_min), static_cast<float>(y_min), static_cast<float>(x_max + 1),
          static_cast<float>(y_max + 1)};
}

}  // namespace potamoi::data
