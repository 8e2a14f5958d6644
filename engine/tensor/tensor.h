// Tensor: a non-owning float32 view (data pointer + Shape). Memory belongs to an Arena
// (per Session scratch), to the Model (weights) or to the caller. Copying a Tensor copies
// the view, never the data.
//
// Each sample (index along dimension 0) is contiguous; samples are batch_stride() floats
// apart, which is numel()/dim(0) for a contiguous tensor and larger for a channel slice of
// a wider tensor (ChannelSlice), so convolutions can read and write channel ranges of a
// concatenation buffer without copies. Ops document whether they accept such views.
//
//   Tensor x = Tensor::Alloc(arena, {n, c, h, w});   // arena-backed, uninitialised
//   float* row = x.data() + (b * x.dim(1) + ch) * x.dim(2) * x.dim(3);
//
// Conventions: feature maps are NCHW ([N, C, H, W]); token sequences are [N, L, D].
// Helpers n()/c()/h()/w() assume rank 4.
#pragma once

#include <cstdint>

#include "engine/base/check.h"
#include "engine/tensor/arena.h"
#include "engine/tensor/shape.h"

namespace potamoi::engine {

class Tensor {
 public:
  Tensor() = default;
  Tensor(float* data, const Shape& shape) : data_(data), shape_(shape) {}
  Tensor(float* data, const Shape& shape, int64_t batch_stride)
      : data_(data), shape_(shape), batch_stride_(batch_stride) {}
  // A read-only input buffer (the engine never writes through views made this way).
  static Tensor View(const float* data, const Shape& shape) {
    return Tensor(const_cast<float*>(data), shape);
  }

  // Uninitialised storage from `arena`, valid until the arena is rewound past it.
  static Tensor Alloc(Arena& arena, const Shape& shape) {
    return Tensor(arena.AllocFloats(shape.numel()), shape);
  }

  float* data() const { return data_; }
  const Shape& shape() const { return shape_; }
  int rank() const { return shape_.rank(); }
  int64_t dim(int i) const { return shape_[i]; }
  int64_t numel() const { return shape_.numel(); }
  bool empty() const { return data_ == nullptr; }

  int64_t n() const { return shape_[0]; }
  int64_t c() const { return shape_[1]; }
  int64_t h() const { return shape_[2]; }
  int64_t w() const { return shape_[3]; }
  int64_t plane() const { return shape_[2] * shape_[3]; }  // H*W of a rank-4 tensor
  // Floats per sample, and the distance between samples.
  int64_t sample_numel() const { return shape_[0] == 0 ? 0 : shape_.numel() / shape_[0]; }
  int64_t batch_stride() const { return batch_stride_ < 0 ? sample_numel() : batch_stride_; }
  bool contiguous() const { return batch_stride() == sample_numel() || shape_[0] <= 1; }
  float* sample_data(int64_t b) const { return data_ + b * batch_stride(); }

  // Channels [c0, c1) of a rank-4 tensor, as a view with this tensor's batch stride.
  Tensor ChannelSlice(int64_t c0, int64_t c1) const {
    POTAMOI_DCHECK(rank() == 4 && 0 <= c0 && c0 <= c1 && c1 <= shape_[1]);
    Shape s = shape_;
    s[1] = c1 - c0;
    return Tensor(data_ + c0 * plane(), s, batch_stride());
  }

  // The same data under another shape with the same number of elements.
  Tensor Reshaped(const Shape& shape) const {
    POTAMOI_DCHECK(shape.numel() == numel() && contiguous());
    return Tensor(data_, shape);
  }
  // Sample `b` of the batch (dimension 0), with dimension 0 set to 1.
  Tensor Sample(int64_t b) const {
    Shape s = shape_;
    s[0] = 1;
    return Tensor(data_ + b * batch_stride(), s);
  }

 private:
  float* data_ = nullptr;
  Shape shape_;
  int64_t batch_stride_ = -1;  // -1: contiguous
};

}  // namespace potamoi::engine
