#include "engine/post/color_check.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "engine/post/prompt_words.h"
#include "opencv2/core/mat.hpp"
#include "opencv2/imgproc.hpp"

namespace potamoi::engine::post {
namespace {

constexpr double kRingMargin = 2;  // content pixels around the half-size ring

ColorName ColorWord(const std::string& w) {
  static constexpr std::array<std::pair<std::string_view, ColorName>, 10> kWords = {{
      {"red", ColorName::kRed},
      {"orange", ColorName::kOrange},
      {"yellow", ColorName::kYellow},
      {"green", ColorName::kGreen},
      {"blue", ColorName::kBlue},
      {"brown", ColorName::kBrown},
      {"white", ColorName::kWhite},
      {"grey", ColorName::kGrey},
      {"gray", ColorName::kGrey},
      {"black", ColorName::kBlack},
  }};
  for (const auto& [word, name] : kWords)
    if (w == word) return name;
  return ColorName::kNone;
}

bool RelationWord(const std::string& w) {
  for (std::string_view r : {"near", "next", "beside", "behind", "alongside", "with", "by",
                             "toward", "towards", "past", "between", "under", "following", "than"})
    if (w == r) return true;
  return false;
}

// Whole-pixel window [x0, x1) x [y0, y1) covering a rectangle of content pixels, clamped.
struct Window {
  int x0, y0, x1, y1;
  int64_t area() const { return x1 > x0 && y1 > y0 ? int64_t{x1 - x0} * (y1 - y0) : 0; }
};

Window Cover(double x1, double y1, double x2, double y2, int w, int h) {
  const auto clamp = [](double v, int hi) {
    return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi)));
  };
  return {clamp(std::floor(x1), w), clamp(std::floor(y1), h), clamp(std::ceil(x2), w),
          clamp(std::ceil(y2), h)};
}

// Summed-area table of the hits, (w + 1) x (h + 1).
std::vector<uint32_t> Integral(const ColorMap& m) {
  const size_t stride = static_cast<size_t>(m.width) + 1;
  std::vector<uint32_t> sum(stride * (static_cast<size_t>(m.height) + 1), 0);
  for (int y = 0; y < m.height; ++y) {
    uint32_t row = 0;
    for (int x = 0; x < m.width; ++x) {
      row += m.hits[static_cast<size_t>(y) * m.width + x];
      sum[(y + 1) * stride + x + 1] = sum[y * stride + x + 1] + row;
    }
  }
  return sum;
}

}  // namespace

ColorName ParseColor(std::string_view prompt) {
  const PromptTokens t = LexPrompt(prompt);
  ColorName found = ColorName::kNone;
  for (size_t i = 0; i < t.size(); ++i) {
    if (RelationWord(t[i].word)) break;
    const ColorName c = ColorWord(t[i].word);
    if (c == ColorName::kNone) continue;
    if (i > 0 && (WordIs(t, i - 1, "not") || WordIs(t, i - 1, "no") || WordIs(t, i - 1, "non")))
      continue;
    if (found != ColorName::kNone && found != c) return ColorName::kNone;
    found = c;
  }
  return found;
}

ColorName NameOfHsv(int h, int s, int v) {
  if (v < 50) return ColorName::kBlack;
  if (s < 70) return v >= 175 ? ColorName::kWhite : ColorName::kGrey;
  if (h < 6 || h >= 165) return ColorName::kRed;
  if (h < 20) return v < 150 ? ColorName::kBrown : ColorName::kOrange;
  if (h < 34) return ColorName::kYellow;
  if (h < 85) return ColorName::kGreen;
  if (h < 135) return ColorName::kBlue;
  return ColorName::kNone;
}

ColorMap MapColor(const cv::Mat& content_rgb, ColorName color, double scale_x, double scale_y) {
  ColorMap m;
  if (color == ColorName::kNone || content_rgb.empty()) return m;
  cv::Mat hsv;
  cv::cvtColor(content_rgb, hsv, cv::COLOR_RGB2HSV);
  m.width = hsv.cols;
  m.height = hsv.rows;
  m.scale_x = scale_x;
  m.scale_y = scale_y;
  m.hits.resize(static_cast<size_t>(m.width) * m.height);
  for (int y = 0; y < m.height; ++y) {
    const uint8_t* px = hsv.ptr<uint8_t>(y);
    uint8_t* out = m.hits.data() + static_cast<size_t>(y) * m.width;
    for (int x = 0; x < m.width; ++x, px += 3) out[x] = NameOfHsv(px[0], px[1], px[2]) == color;
  }
  return m;
}

std::vector<double> ObjectShares(const ColorMap& m, std::span<const ColorAnswer> targets) {
  std::vector<double> shares(targets.size(), 0.0);
  if (m.empty()) return shares;
  const std::vector<uint32_t> sum = Integral(m);
  const size_t stride = static_cast<size_t>(m.width) + 1;
  const auto count = [&](const Window& r) -> int64_t {
    if (r.area() == 0) return 0;
    return int64_t{sum[r.y1 * stride + r.x1]} - sum[r.y0 * stride + r.x1] -
           sum[r.y1 * stride + r.x0] + sum[r.y0 * stride + r.x0];
  };
  for (size_t i = 0; i < targets.size(); ++i) {
    const std::array<float, 4>& b = targets[i].box;
    const double x1 = b[0] * m.scale_x, y1 = b[1] * m.scale_y;
    const double x2 = b[2] * m.scale_x, y2 = b[3] * m.scale_y;
    const double gx = (x2 - x1) / 2 + kRingMargin, gy = (y2 - y1) / 2 + kRingMargin;
    const Window inner = Cover(x1, y1, x2, y2, m.width, m.height);
    const Window outer = Cover(x1 - gx, y1 - gy, x2 + gx, y2 + gy, m.width, m.height);
    const int64_t n_inner = inner.area();
    if (n_inner == 0) continue;
    const int64_t in = count(inner);
    const double ring = static_cast<double>(count(outer) - in) /
                        static_cast<double>(std::max<int64_t>(outer.area() - n_inner, 1));
    shares[i] = std::max(0.0, static_cast<double>(in) / static_cast<double>(n_inner) - ring);
  }
  return shares;
}

std::vector<ColorVerdict> CheckColors(const ColorMap& map, std::span<const ColorAnswer> targets,
                                      const ColorCheckParams& params) {
  std::vector<ColorVerdict> v(targets.size());
  if (map.empty() || targets.empty()) return v;
  const std::vector<double> shares = ObjectShares(map, targets);
  float best = 0;
  for (const ColorAnswer& t : targets) best = std::max(best, t.score);
  double top = 0;
  for (size_t i = 0; i < targets.size(); ++i)
    if (targets[i].score >= params.candidate_ratio * best) top = std::max(top, shares[i]);
  if (top < params.min_share) return v;
  for (size_t i = 0; i < targets.size(); ++i) {
    if (shares[i] < params.share_ratio * top) {
      v[i].factor = params.mismatch_factor;
      v[i].mismatch = true;
    }
  }
  return v;
}

}  // namespace potamoi::engine::post
