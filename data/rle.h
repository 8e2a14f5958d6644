// COCO run-length encoding of binary masks, as pycocotools does it: runs over the
// column-major (Fortran-order) flattened mask, starting with a (possibly empty) run of
// zeros; the compressed string form is pycocotools' LEB128-like text encoding.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace potamoi::data {

struct RleMask {
  int height = 0, width = 0;
  std::vector<uint32_t> counts;  // alternating runs, zeros first; sum = height * width

  bool empty() const { return counts.empty(); }
  uint64_t Area() const;  // number of foreground pixels

  bool operator==(const RleMask&) const = default;
};

// Encodes a row-major mask (nonzero = foreground) of height x width bytes. Like pycocotools
// the result always has at least one count: an all-background mask is {h*w}, a full one
// {0, h*w}, a 0x0 one {0}.
RleMask EncodeMask(const uint8_t* row_major, int height, int width);
// An all-background mask: counts {height * width}, as EncodeMask gives for zeros. Use it
// for Annotation::mask when there are no targets (Union of no masks is 0x0).
RleMask EmptyMask(int height, int width);
// Decodes to a row-major 0/1 mask of height x width bytes.
std::vector<uint8_t> DecodeMask(const RleMask& rle);

// pycocotools compressed string form ("counts" as a string): count i is stored as the
// delta against count i-2 when i > 2 (sic, pycocotools' rule), in 5-bit little-endian
// chunks, 0x20 = more chunks follow, 0x10 in the last chunk = negative, each chunk + '0'.
// DecompressCounts returns InvalidArgument naming the byte position and the reason for a
// character outside '0'..'o', a truncated value, an over-long value or a count outside
// [0, 2^32).
std::string CompressCounts(const std::vector<uint32_t>& counts);
absl::StatusOr<std::vector<uint32_t>> DecompressCounts(std::string_view text);

// Validates that height, width >= 0 and counts sum to height * width (empty counts are
// accepted only for a 0-pixel mask); InvalidArgument otherwise. Zero-length runs inside the
// list are allowed, as pycocotools allows them.
absl::Status Validate(const RleMask& rle);

// Set operations and geometry on runs, without decoding to pixels. All thread-safe.
// Union: masks must all be of one size; those whose size differs from the first are
// ignored. The union of no masks is a default (0x0, empty) RleMask.
RleMask Union(const std::vector<RleMask>& masks);
// Foreground pixels in both; 0 when the sizes differ.
uint64_t IntersectionArea(const RleMask& a, const RleMask& b);
// Intersection over union of the foregrounds; 0 when the union is empty or sizes differ.
double Iou(const RleMask& a, const RleMask& b);
// Bounding box [x1, y1, x2, y2) of the foreground; all zeros when empty.
std::array<float, 4> BoundingBox(const RleMask& rle);

}  // namespace potamoi::data
