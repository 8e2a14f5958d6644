// Naive scalar reference versions of the engine's ops, written for clarity, not speed:
// direct loops in double precision, no threads, no scratch. The op conformance tests
// (tests/engine/ops_conformance_test.cc) compare the optimised kernels with these on odd
// shapes. All tensors are contiguous row-major std::vector<float> with shapes passed
// explicitly; conventions as the optimised ops (PyTorch semantics).
#pragma once

#include <cstdint>
#include <vector>

#include "engine/ops/activation.h"

namespace potamoi::engine::reference {

using Vec = std::vector<float>;

float Activate(Activation act, float x);

// x [n, cin, h, w], w [cout, cin/groups, kh, kw], b [cout] or empty.
Vec Conv2d(const Vec& x, int n, int cin, int h, int w, const Vec& weight, const Vec& bias, int cout,
           int kh, int kw, int stride_h, int stride_w, int pad_h, int pad_w, int groups,
           Activation act);
// x [n, cin, h, w], w [cin, cout, k, k], stride k.
Vec ConvTranspose2d(const Vec& x, int n, int cin, int h, int w, const Vec& weight, const Vec& bias,
                    int cout, int k);
// x [rows, in], w [out, in].
Vec Linear(const Vec& x, int rows, int in, const Vec& weight, const Vec& bias, int out,
           Activation act);
Vec LayerNorm(const Vec& x, int rows, int dim, const Vec& gamma, const Vec& beta, float eps);
// Rows of [rows, cols]; mask [cols] (0 = excluded) or empty.
Vec Softmax(const Vec& x, int rows, int cols, float scale, const std::vector<uint8_t>& mask);
// q [b, lq, heads*dh], k, v [b, lk, heads*dh] token-major; mask [b, lk] or empty.
Vec Attention(const Vec& q, const Vec& k, const Vec& v, int b, int heads, int lq, int lk, int dh,
              float scale, const std::vector<uint8_t>& mask);
Vec AdaptiveAvgPool2d(const Vec& x, int n, int c, int h, int w, int oh, int ow);
Vec ResizeBilinear(const Vec& x, int n, int c, int h, int w, int oh, int ow);
// -> [n, 2, h, w] (mean, max over channels).
Vec ChannelMeanMax(const Vec& x, int n, int c, int h, int w);

}  // namespace potamoi::engine::reference
