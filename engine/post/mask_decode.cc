#include "engine/post/mask_decode.h"

#include <algorithm>
#include <cmath>

namespace potamoi::engine::post {

void MaskDecoder::NearestIndices(int src, int dst, std::vector<int>* out) {
  // OpenCV resizeNN: ifx = 1 / (dst / src); sx = min(cvFloor(x * ifx), src - 1).
  const double inv = 1.0 / (static_cast<double>(dst) / src);
  out->resize(dst);
  for (int x = 0; x < dst; ++x) {
    (*out)[x] = std::min(static_cast<int>(std::floor(x * inv)), src - 1);
  }
}

void MaskDecoder::DecodeUnion(const float* seg, int num_classes, const pre::ResizeGeometry& g,
                              float fg_threshold) {
  const int64_t plane = int64_t{g.input_h} * g.input_w;
  src_w_ = g.content_w;
  src_h_ = g.content_h;
  columns_.resize(int64_t{src_w_} * src_h_);
  // softmax(l)[1] > t  <=>  l1 - l0 > log(t / (1 - t)); the same float32 margin as decode.py.
  const float margin = static_cast<float>(
      std::log(static_cast<double>(fg_threshold) / (1.0 - static_cast<double>(fg_threshold))));
  for (int y = 0; y < src_h_; ++y) {
    const int64_t row = int64_t{y + g.pad_y} * g.input_w + g.pad_x;
    for (int x = 0; x < src_w_; ++x) {
      const int64_t p = row + x;
      if (num_classes == 2) {
        columns_[int64_t{x} * src_h_ + y] = seg[plane + p] - seg[p] > margin ? 1 : 0;
        continue;
      }
      float best = seg[p];
      uint8_t arg = 0;
      for (int c = 1; c < num_classes; ++c) {
        if (seg[c * plane + p] > best) {
          best = seg[c * plane + p];
          arg = static_cast<uint8_t>(c);
        }
      }
      columns_[int64_t{x} * src_h_ + y] = arg;
    }
  }
  NearestIndices(src_w_, g.orig_w, &x_src_);
  NearestIndices(src_h_, g.orig_h, &y_src_);
  // Foreground runs of each source column, expanded to original rows. y_src_ is
  // non-decreasing, so each source row covers a contiguous band of original rows.
  runs_.clear();
  run_begin_.assign(src_w_ + 1, 0);
  for (int xs = 0; xs < src_w_; ++xs) {
    run_begin_[xs] = static_cast<uint32_t>(runs_.size());
    const uint8_t* col = columns_.data() + int64_t{xs} * src_h_;
    int y = 0;
    const int h0 = g.orig_h;
    while (y < h0) {
      if (col[y_src_[y]] == 0) {
        ++y;
        continue;
      }
      const int start = y;
      while (y < h0 && col[y_src_[y]] != 0) ++y;
      runs_.push_back({static_cast<uint32_t>(start), static_cast<uint32_t>(y)});
    }
  }
  run_begin_[src_w_] = static_cast<uint32_t>(runs_.size());
}

std::vector<uint8_t> MaskDecoder::RowMajor() const {
  const int w = width(), h = height();
  std::vector<uint8_t> out(int64_t{w} * h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) out[int64_t{y} * w + x] = At(x, y) ? 1 : 0;
  }
  return out;
}

data::RleMask MaskDecoder::Encode(int x0, int x1, int y0, int y1) const {
  // Column-major runs, zeros first, restricted to [x0, x1) x [y0, y1): a background run is
  // extended until the next foreground run starts, which is what data::EncodeMask writes.
  const uint64_t h = static_cast<uint64_t>(height());
  data::RleMask rle;
  rle.height = height();
  rle.width = width();
  uint64_t pos = 0;                   // column-major index where the pending background run starts
  uint64_t fg_start = 0, fg_end = 0;  // the pending foreground run [fg_start, fg_end)
  bool have_fg = false;
  const auto emit = [&](uint64_t start, uint64_t end) {
    if (have_fg && start == fg_end) {  // continues across a column boundary
      fg_end = end;
      return;
    }
    if (have_fg) {
      rle.counts.push_back(static_cast<uint32_t>(fg_start - pos));
      rle.counts.push_back(static_cast<uint32_t>(fg_end - fg_start));
      pos = fg_end;
    }
    fg_start = start;
    fg_end = end;
    have_fg = true;
  };
  for (int x = x0; x < x1; ++x) {
    const int xs = x_src_[x];
    const uint64_t base = static_cast<uint64_t>(x) * h;
    for (uint32_t r = run_begin_[xs]; r < run_begin_[xs + 1]; ++r) {
      const uint32_t a = std::max<uint32_t>(runs_[r].y0, y0);
      const uint32_t b = std::min<uint32_t>(runs_[r].y1, y1);
      if (a < b) emit(base + a, base + b);
    }
  }
  if (have_fg) {
    rle.counts.push_back(static_cast<uint32_t>(fg_start - pos));
    rle.counts.push_back(static_cast<uint32_t>(fg_end - fg_start));
    pos = fg_end;
  }
  const uint64_t total = h * static_cast<uint64_t>(width());
  if (pos < total || rle.counts.empty()) rle.counts.push_back(static_cast<uint32_t>(total - pos));
  return rle;
}

data::RleMask MaskDecoder::UnionRle() const { return Encode(0, width(), 0, height()); }

std::array<int, 4> MaskDecoder::BoxPixels(const std::array<float, 4>& box, int width, int height) {
  const auto edge = [](float v, int hi) {
    const double e = std::floor(static_cast<double>(v) + 0.5);
    return static_cast<int>(std::clamp(std::isnan(e) ? 0.0 : e, 0.0, static_cast<double>(hi)));
  };
  std::array<int, 4> r = {edge(box[0], width), edge(box[1], height), edge(box[2], width),
                          edge(box[3], height)};
  r[2] = std::max(r[2], r[0]);
  r[3] = std::max(r[3], r[1]);
  return r;
}

data::RleMask MaskDecoder::TargetRle(const std::array<float, 4>& box) const {
  const auto p = BoxPixels(box, width(), height());
  return Encode(p[0], p[2], p[1], p[3]);
}

namespace {

// The points whose pixel (floor(u), floor(v)) lies in the box pixels p and passes keep.
template <typename Keep>
void CollectReturns(const std::array<int, 4>& p,
                    std::span<const PreparedSample::ProjectedPoint> points, Keep keep,
                    std::vector<RadarReturn>* out) {
  out->clear();
  for (const auto& pt : points) {
    const int x = static_cast<int>(std::floor(pt.u)), y = static_cast<int>(std::floor(pt.v));
    if (x < p[0] || x >= p[2] || y < p[1] || y >= p[3] || !keep(x, y)) continue;
    out->push_back({pt.range, pt.velocity});
  }
}

TargetRadar FromCluster(std::vector<RadarReturn>* returns, bool from_box) {
  const RadarCluster c = NearestRadarCluster(returns);
  TargetRadar r;
  r.count = c.count;
  r.range_m = c.range_m;
  r.velocity_mps = c.velocity_mps;
  r.from_box = from_box && c.count > 0;
  return r;
}

}  // namespace

TargetRadar BoxRadarStats(const std::array<float, 4>& box,
                          std::span<const PreparedSample::ProjectedPoint> points, int width,
                          int height, std::vector<RadarReturn>* scratch) {
  CollectReturns(
      MaskDecoder::BoxPixels(box, width, height), points, [](int, int) { return true; }, scratch);
  return FromCluster(scratch, /*from_box=*/true);
}

TargetRadar MaskDecoder::TargetRadarStats(const std::array<float, 4>& box,
                                          std::span<const PreparedSample::ProjectedPoint> points) {
  if (width() == 0 || height() == 0) return {};
  CollectReturns(
      BoxPixels(box, width(), height()), points, [this](int x, int y) { return At(x, y); },
      &returns_);
  if (!returns_.empty()) return FromCluster(&returns_, /*from_box=*/false);
  return BoxRadarStats(box, points, width(), height(), &returns_);
}

}  // namespace potamoi::engine::post
