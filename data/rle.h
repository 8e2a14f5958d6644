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
};

// Encodes a row-major mask (nonzero = foreground) of height x width bytes.
RleMask EncodeMask(const uint8_t* row_major, int height, int width);
// Decodes to a row-major 0/1 mask of height x width bytes.
std::vector<uint8_t> DecodeMask(const RleMask& rle);

// pycocotools compressed string form ("counts" as a string).
std::string CompressCounts(const std::vector<uint32_t>& counts);
absl::StatusOr<std::vector<uint32_t>> DecompressCounts(std::string_view text);

// Validates that counts sum to height * width; InvalidArgument otherwise.
absl::Status Validate(const RleMask& rle);

// Set operations and geometry on RLE without decoding to pixels where possible.
RleMask Union(const std::vector<RleMask>& masks);  // all of one size
uint64_t IntersectionArea(const RleMask& a, const RleMask& b);
double Iou(const RleMask& a, const RleMask& b);
// Bounding box [x1, y1, x2, y2) of the foreground; all zeros when empty.
std::array<float, 4> BoundingBox(const RleMask& rle);

}  // namespace potamoi::data
