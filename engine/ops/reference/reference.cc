#include "engine/ops/reference/reference.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace potamoi::engine::reference {

float Activate(Activation act, float x) {
  const double v = x;
  switch (act) {
    case Activation::kNone:
      return x;
    case Activation::kRelu:
      return x > 0 ? x : 0.0f;
    case Activation::kGelu:
      return static_cast<float>(0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0))));
    case Activation::kGeluTanh:
      return static_cast<float>(
          0.5 * v * (1.0 + std::tanh(std::sqrt(2.0 / M_PI) * (v + 0.044715 * v * v * v))));
    case Activation::kSilu:
      return static_cast<float>(v / (1.0 + std::exp(-v)));
    case Activation::kSigmoid:
      return static_cast<float>(1.0 / (1.0 + std::exp(-v)));
    case Activation::kTanh:
      return static_cast<float>(std::tanh(v));
  }
  return x;
}

Vec Conv2d(const Vec& x, int n, int cin, int h, int w, const Vec& weight, const Vec& bias, int cout,
           int kh, int kw, int sh, int sw, int ph, int pw, int groups, Activation act) {
  const int ho = (h + 2 * ph - kh) / sh + 1, wo = (w + 2 * pw - kw) / sw + 1;
  const int cin_g = cin / groups, cout_g = cout / groups;
  Vec y(static_cast<size_t>(n) * cout * ho * wo);
  for (int b = 0; b < n; ++b)
    for (int co = 0; co < cout; ++co) {
      const int g = co / cout_g;
      for (int oy = 0; oy < ho; ++oy)
        for (int ox = 0; ox < wo; ++ox) {
          double acc = bias.empty() ? 0.0 : bias[co];
          for (int ci = 0; ci < cin_g; ++ci)
            for (int ky = 0; ky < kh; ++ky)
              for (int kx = 0; kx < kw; ++kx) {
                const int iy = oy * sh - ph + ky, ix = ox * sw - pw + kx;
                if (iy < 0 || iy >= h || ix < 0 || ix >= w) continue;
                acc += static_cast<double>(
                           x[((static_cast<size_t>(b) * cin + g * cin_g + ci) * h + iy) * w + ix]) *
                       weight[((static_cast<size_t>(co) * cin_g + ci) * kh + ky) * kw + kx];
              }
          y[((static_cast<size_t>(b) * cout + co) * ho + oy) * wo + ox] =
              Activate(act, static_cast<float>(acc));
        }
    }
  return y;
}

Vec ConvTranspose2d(const Vec& x, int n, int cin, int h, int w, const Vec& weight, const Vec& bias,
                    int cout, int k) {
  const int ho = h * k, wo = w * k;
  Vec y(static_cast<size_t>(n) * cout * ho * wo);
  for (int b = 0; b < n; ++b)
    for (int co = 0; co < cout; ++co)
      for (int oy = 0; oy < ho; ++oy)
        for (int ox = 0; ox < wo; ++ox) {
          const int i = oy / k, j = ox / k, dy = oy % k, dx = ox % k;
          double acc = bias.empty() ? 0.0 : bias[co];
          for (int ci = 0; ci < cin; ++ci)
            acc += static_cast<double>(x[((static_cast<size_t>(b) * cin + ci) * h + i) * w + j]) *
                   weight[((static_cast<size_t>(ci) * cout + co) * k + dy) * k + dx];
          y[((static_cast<size_t>(b) * cout + co) * ho + oy) * wo + ox] = static_cast<float>(acc);
        }
  return y;
}

Vec Linear(const Vec& x, int rows, int in, const Vec& weight, const Vec& bias, int out,
           Activation act) {
  Vec y(static_cast<size_t>(rows) * out);
  for (int r = 0; r < rows; ++r)
    for (int o = 0; o < out; ++o) {
      double acc = bias.empty() ? 0.0 : bias[o];
      for (int i = 0; i < in; ++i)
        acc += static_cast<double>(x[static_cast<size_t>(r) * in + i]) *
               weight[static_cast<size_t>(o) * in + i];
      y[static_cast<size_t>(r) * out + o] = Activate(act, static_cast<float>(acc));
    }
  return y;
}

Vec LayerNorm(const Vec& x, int rows, int dim, const Vec& gamma, const Vec& beta, float eps) {
  Vec y(x.size());
  for (int r = 0; r < rows; ++r) {
    double mean = 0, var = 0;
    for (int i = 0; i < dim; ++i) mean += x[static_cast<size_t>(r) * dim + i];
    mean /= dim;
    for (int i = 0; i < dim; ++i) {
      const double d = x[static_cast<size_t>(r) * dim + i] - mean;
      var += d * d;
    }
    var /= dim;
    for (int i = 0; i < dim; ++i)
      y[static_cast<size_t>(r) * dim + i] = static_cast<float>(
          (x[static_cast<size_t>(r) * dim + i] - mean) / std::sqrt(var + eps) * gamma[i] + beta[i]);
  }
  return y;
}

Vec Softmax(const Vec& x, int rows, int cols, float scale, const std::vector<uint8_t>& mask) {
  Vec y(x.size());
  for (int r = 0; r < rows; ++r) {
    double m = -std::numeric_limits<double>::infinity();
    for (int j = 0; j < cols; ++j)
      if (mask.empty() || mask[j])
        m = std::max(m, static_cast<double>(scale) * x[static_cast<size_t>(r) * cols + j]);
    double sum = 0;
    for (int j = 0; j < cols; ++j)
      if (mask.empty() || mask[j])
        sum += std::exp(static_cast<double>(scale) * x[static_cast<size_t>(r) * cols + j] - m);
    for (int j = 0; j < cols; ++j)
      y[static_cast<size_t>(r) * cols + j] =
          (mask.empty() || mask[j]) && sum > 0
              ? static_cast<float>(
                    std::exp(static_cast<double>(scale) * x[static_cast<size_t>(r) * cols + j] -
                             m) /
                    sum)
              : 0.0f;
  }
  return y;
}

Vec Attention(const Vec& q, const Vec& k, const Vec& v, int b, int heads, int lq, int lk, int dh,
              float scale, const std::vector<uint8_t>& mask) {
  const int d = heads * dh;
  Vec o(static_cast<size_t>(b) * lq * d);
  for (int s = 0; s < b; ++s)
    for (int h = 0; h < heads; ++h) {
      Vec scores(static_cast<size_t>(lq) * lk);
      for (int i = 0; i < lq; ++i)
        for (int j = 0; j < lk; ++j) {
          double acc = 0;
          for (int e = 0; e < dh; ++e)
            acc += static_cast<double>(q[(static_cast<size_t>(s) * lq + i) * d + h * dh + e]) *
                   k[(static_cast<size_t>(s) * lk + j) * d + h * dh + e];
          scores[static_cast<size_t>(i) * lk + j] = static_cast<float>(acc);
        }
      std::vector<uint8_t> m;
      if (!mask.empty())
        m.assign(mask.begin() + static_cast<size_t>(s) * lk,
                 mask.begin() + static_cast<size_t>(s + 1) * lk);
      const Vec p = Softmax(scores, lq, lk, scale, m);
      for (int i = 0; i < lq; ++i)
        for (int e = 0; e < dh; ++e) {
          double acc = 0;
          for (int j = 0; j < lk; ++j)
            acc += static_cast<double>(p[static_cast<size_t>(i) * lk + j]) *
                   v[(static_cast<size_t>(s) * lk + j) * d + h * dh + e];
          o[(static_cast<size_t>(s) * lq + i) * d + h * dh + e] = static_cast<float>(acc);
        }
    }
  return o;
}

Vec AdaptiveAvgPool2d(const Vec& x, int n, int c, int h, int w, int oh, int ow) {
  Vec y(static_cast<size_t>(n) * c * oh * ow);
  for (int p = 0; p < n * c; ++p)
    for (int i = 0; i < oh; ++i)
      for (int j = 0; j < ow; ++j) {
        const int y0 = static_cast<int>(std::floor(static_cast<double>(i) * h / oh));
        const int y1 = static_cast<int>(std::ceil(static_cast<double>(i + 1) * h / oh));
        const int x0 = static_cast<int>(std::floor(static_cast<double>(j) * w / ow));
        const int x1 = static_cast<int>(std::ceil(static_cast<double>(j + 1) * w / ow));
        double sum = 0;
        for (int yy = y0; yy < y1; ++yy)
          for (int xx = x0; xx < x1; ++xx) sum += x[(static_cast<size_t>(p) * h + yy) * w + xx];
        y[(static_cast<size_t>(p) * oh + i) * ow + j] =
            static_cast<float>(sum / ((y1 - y0) * (x1 - x0)));
      }
  return y;
}

Vec ResizeBilinear(const Vec& x, int n, int c, int h, int w, int oh, int ow) {
  Vec y(static_cast<size_t>(n) * c * oh * ow);
  auto src = [](int d, int in, int out, int* i0, int* i1, double* l) {
    double s = (d + 0.5) * in / out - 0.5;
    if (s < 0) s = 0;
    *i0 = std::min(static_cast<int>(std::floor(s)), in - 1);
    *i1 = std::min(*i0 + 1, in - 1);
    *l = s - *i0;
  };
  for (int p = 0; p < n * c; ++p)
    for (int i = 0; i < oh; ++i)
      for (int j = 0; j < ow; ++j) {
        int a0, a1, b0, b1;
        double ly, lx;
        src(i, h, oh, &a0, &a1, &ly);
        src(j, w, ow, &b0, &b1, &lx);
        auto at = [&](int yy, int xx) {
          return static_cast<double>(x[(static_cast<size_t>(p) * h + yy) * w + xx]);
        };
        y[(static_cast<size_t>(p) * oh + i) * ow + j] =
            static_cast<float>((1 - ly) * ((1 - lx) * at(a0, b0) + lx * at(a0, b1)) +
                               ly * ((1 - lx) * at(a1, b0) + lx * at(a1, b1)));
      }
  return y;
}

Vec ChannelMeanMax(const Vec& x, int n, int c, int h, int w) {
  Vec y(static_cast<size_t>(n) * 2 * h * w);
  for (int b = 0; b < n; ++b)
    for (int p = 0; p < h * w; ++p) {
      double sum = 0;
      float mx = -std::numeric_limits<float>::infinity();
      for (int ch = 0; ch < c; ++ch) {
        const float v = x[(static_cast<size_t>(b) * c + ch) * h * w + p];
        sum += v;
        mx = std::max(mx, v);
      }
      y[(static_cast<size_t>(b) * 2) * h * w + p] = static_cast<float>(sum / c);
      y[(static_cast<size_t>(b) * 2 + 1) * h * w + p] = mx;
    }
  return y;
}

}  // namespace potamoi::engine::reference
