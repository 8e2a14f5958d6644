// Shape: up to 4 dimensions, row-major (the last dimension is contiguous). Feature maps
// are [N, C, H, W]; token sequences are [N, L, D]; matrices are [rows, cols].
#pragma once

#include <array>
#include <cstdint>
#include <initializer_list>
#include <string>

#include "absl/strings/str_join.h"

namespace potamoi::engine {

class Shape {
 public:
  static constexpr int kMaxRank = 4;

  Shape() = default;
  Shape(std::initializer_list<int64_t> dims) {
    for (int64_t d : dims) dims_[rank_++] = d;
  }
  template <typename It>
  static Shape FromRange(It begin, It end) {
    Shape s;
    for (; begin != end && s.rank_ < kMaxRank; ++begin) s.dims_[s.rank_++] = *begin;
    return s;
  }

  int rank() const { return rank_; }
  int64_t operator[](int i) const { return dims_[i]; }
  int64_t& operator[](int i) { return dims_[i]; }
  int64_t numel() const {
    int64_t n = 1;
    for (int i = 0; i < rank_; ++i) n *= dims_[i];
    return n;
  }
  bool operator==(const Shape& o) const {
    if (rank_ != o.rank_) return false;
    for (int i = 0; i < rank_; ++i)
      if (dims_[i] != o.dims_[i]) return false;
    return true;
  }
  bool operator!=(const Shape& o) const { return !(*this == o); }
  // "[1, 3, 640, 640]"
  std::string ToString() const {
    return "[" + absl::StrJoin(dims_.begin(), dims_.begin() + rank_, ", ") + "]";
  }

 private:
  std::array<int64_t, kMaxRank> dims_{};
  int rank_ = 0;
};

}  // namespace potamoi::engine
