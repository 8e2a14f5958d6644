#include "data/rle.h"

#include <random>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace potamoi::data {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

// 3x4, row-major:      column-major flattening (col0, col1, col2, col3):
//   0 1 1 0            0 0 1 | 1 1 1 | 1 0 0 | 0 0 1
//   0 1 0 0            runs: 2 zeros, 5 ones, 4 zeros, 1 one
//   1 1 0 1
const std::vector<uint8_t> k3x4 = {0, 1, 1, 0, 0, 1, 0, 0, 1, 1, 0, 1};

// A 25x25 mask with rows and columns [lo, hi) set, as in pycocotools-compatibility tests.
std::vector<uint8_t> Square25(int lo, int hi) {
  std::vector<uint8_t> m(25 * 25, 0);
  for (int y = lo; y < hi; ++y) {
    for (int x = lo; x < hi; ++x) m[y * 25 + x] = 1;
  }
  return m;
}

TEST(Rle, EncodesColumnMajorRunsStartingWithZeros) {
  const RleMask rle = EncodeMask(k3x4.data(), 3, 4);
  EXPECT_EQ(rle.height, 3);
  EXPECT_EQ(rle.width, 4);
  EXPECT_THAT(rle.counts, ElementsAre(2, 5, 4, 1));
  EXPECT_EQ(rle.Area(), 6u);
}

TEST(Rle, DecodeInvertsEncode3x4) { EXPECT_EQ(DecodeMask(EncodeMask(k3x4.data(), 3, 4)), k3x4); }

TEST(Rle, EncodeTreatsAnyNonzeroAsForeground) {
  const std::vector<uint8_t> m = {0, 255, 7, 0};
  EXPECT_THAT(EncodeMask(m.data(), 2, 2).counts, ElementsAre(1, 2, 1));
}

TEST(Rle, EmptyAndFullMasks) {
  const std::vector<uint8_t> zeros(12, 0), ones(12, 1);
  EXPECT_THAT(EncodeMask(zeros.data(), 3, 4).counts, ElementsAre(12));
  EXPECT_THAT(EncodeMask(ones.data(), 3, 4).counts, ElementsAre(0, 12));
  EXPECT_THAT(EncodeMask(nullptr, 0, 0).counts, ElementsAre(0));
  EXPECT_EQ(EmptyMask(3, 4), EncodeMask(zeros.data(), 3, 4));
  EXPECT_EQ(DecodeMask(EmptyMask(3, 4)), zeros);
  EXPECT_EQ(DecodeMask(EncodeMask(ones.data(), 3, 4)), ones);
  EXPECT_EQ(BoundingBox(EmptyMask(3, 4)), (std::array<float, 4>{0, 0, 0, 0}));
  EXPECT_EQ(BoundingBox(EncodeMask(ones.data(), 3, 4)), (std::array<float, 4>{0, 0, 4, 3}));
}

TEST(Rle, CompressesHandComputedCounts) {
  // 2, 5, 4 literal; count 3 is 1 - counts[1] = -4: chunk 28 with sign bit -> 'L'.
  EXPECT_EQ(CompressCounts({2, 5, 4, 1}), "254L");
  // 100 = 4 + 3*32: chunks 4|0x20 -> 'T', 3 -> '3'. 50 = 18 + 32: 18 has the sign bit set so
  // it needs a continuation: 18|0x20 -> 'b', 1 -> '1'.
  EXPECT_EQ(CompressCounts({100, 50}), "T3b1");
  // Index 2 is stored literally (pycocotools deltas only from index 3): 20 -> 'd0'.
  EXPECT_EQ(CompressCounts({0, 5, 20}), "05d0");
  EXPECT_EQ(CompressCounts({}), "");
  EXPECT_EQ(CompressCounts({0}), "0");
}

TEST(Rle, MatchesKnownPycocotoolsStrings) {
  // Strings pycocotools produces for 25x25 masks with a 5x5 square at [lo, lo+5)^2, as
  // recorded in public pycocotools-compatibility test suites (e.g. pytorchcocotools).
  struct Case {
    int lo;
    const char* counts;
  };
  for (const Case& c :
       {Case{0, "05d00000000d?"}, Case{5, "R45d00000000b;"}, Case{20, "X`05d00000000"}}) {
    const std::vector<uint8_t> mask = Square25(c.lo, c.lo + 5);
    const RleMask rle = EncodeMask(mask.data(), 25, 25);
    EXPECT_EQ(CompressCounts(rle.counts), c.counts) << "lo=" << c.lo;
    absl::StatusOr<std::vector<uint32_t>> back = DecompressCounts(c.counts);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(*back, rle.counts) << "lo=" << c.lo;
    EXPECT_EQ(BoundingBox(rle),
              (std::array<float, 4>{float(c.lo), float(c.lo), float(c.lo + 5), float(c.lo + 5)}))
        << "lo=" << c.lo;
  }
  // rpycocotools' documented pair: counts [5, 2, 2, 2, 5] <-> "52203".
  EXPECT_EQ(CompressCounts({5, 2, 2, 2, 5}), "52203");
}

TEST(Rle, DecompressHandComputedStrings) {
  absl::StatusOr<std::vector<uint32_t>> c = DecompressCounts("254L");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_THAT(*c, ElementsAre(2, 5, 4, 1));
  c = DecompressCounts("T3b1");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_THAT(*c, ElementsAre(100, 50));
  c = DecompressCounts("");
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->empty());
}

TEST(Rle, CompressRoundTripsExtremeCounts) {
  const std::vector<uint32_t> counts = {0, 4294967295u, 0, 4294967295u, 1, 0, 31, 32, 16, 15};
  absl::StatusOr<std::vector<uint32_t>> back = DecompressCounts(CompressCounts(counts));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, counts);
}

TEST(Rle, RandomMasksRoundTrip) {
  std::mt19937 rng(12345);
  for (int trial = 0; trial < 200; ++trial) {
    const int h = 1 + rng() % 40, w = 1 + rng() % 40;
    const double density = (rng() % 100) / 100.0;
    std::bernoulli_distribution fg(density);
    std::vector<uint8_t> mask(h * w);
    for (uint8_t& p : mask) p = fg(rng);
    const RleMask rle = EncodeMask(mask.data(), h, w);
    ASSERT_TRUE(Validate(rle).ok()) << "trial " << trial;
    EXPECT_EQ(DecodeMask(rle), mask) << "trial " << trial;
    absl::StatusOr<std::vector<uint32_t>> back = DecompressCounts(CompressCounts(rle.counts));
    ASSERT_TRUE(back.ok()) << "trial " << trial << ": " << back.status();
    EXPECT_EQ(*back, rle.counts) << "trial " << trial;
    uint64_t area = 0;
    for (uint8_t p : mask) area += p;
    EXPECT_EQ(rle.Area(), area) << "trial " << trial;
  }
}

// Pixel-level reference for the set operations.
struct PixelStats {
  uint64_t inter = 0, uni = 0;
  std::array<float, 4> box{0, 0, 0, 0};
};

TEST(Rle, SetOperationsMatchPixelReference) {
  std::mt19937 rng(99);
  for (int trial = 0; trial < 100; ++trial) {
    const int h = 1 + rng() % 30, w = 1 + rng() % 30;
    std::vector<uint8_t> a(h * w), b(h * w), c(h * w);
    std::bernoulli_distribution fa(0.3), fb(0.6), fc(0.05);
    for (int i = 0; i < h * w; ++i) {
      a[i] = fa(rng);
      b[i] = fb(rng);
      c[i] = fc(rng);
    }
    uint64_t inter = 0, uni = 0;
    std::vector<uint8_t> u(h * w);
    int x1 = w, y1 = h, x2 = -1, y2 = -1;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int i = y * w + x;
        inter += a[i] && b[i];
        uni += a[i] || b[i];
        u[i] = a[i] || b[i] || c[i];
        if (c[i]) {
          x1 = std::min(x1, x);
          y1 = std::min(y1, y);
          x2 = std::max(x2, x);
          y2 = std::max(y2, y);
        }
      }
    }
    const RleMask ra = EncodeMask(a.data(), h, w), rb = EncodeMask(b.data(), h, w),
                  rc = EncodeMask(c.data(), h, w);
    EXPECT_EQ(IntersectionArea(ra, rb), inter) << "trial " << trial;
    EXPECT_DOUBLE_EQ(Iou(ra, rb), uni == 0 ? 0.0 : double(inter) / double(uni))
        << "trial " << trial;
    EXPECT_EQ(Union({ra, rb, rc}), EncodeMask(u.data(), h, w)) << "trial " << trial;
    const std::array<float, 4> box =
        x2 < 0 ? std::array<float, 4>{0, 0, 0, 0}
               : std::array<float, 4>{float(x1), float(y1), float(x2 + 1), float(y2 + 1)};
    EXPECT_EQ(BoundingBox(rc), box) << "trial " << trial;
  }
}

TEST(Rle, BoundingBoxOfRunWrappingColumns) {
  // 3x3, foreground at (y=2, x=0) and (y=0, x=1): one run across the column boundary.
  const RleMask rle{3, 3, {2, 2, 5}};
  EXPECT_EQ(BoundingBox(rle), (std::array<float, 4>{0, 0, 2, 3}));
}

TEST(Rle, ZeroLengthRunsAreHandled) {
  const RleMask odd{2, 2, {1, 1, 0, 1, 1}};  // same pixels as {1, 2, 1}
  ASSERT_TRUE(Validate(odd).ok());
  EXPECT_EQ(odd.Area(), 2u);
  EXPECT_EQ(DecodeMask(odd), DecodeMask(RleMask{2, 2, {1, 2, 1}}));
  EXPECT_EQ(Union({odd}), (RleMask{2, 2, {1, 2, 1}}));
  EXPECT_DOUBLE_EQ(Iou(odd, RleMask{2, 2, {1, 2, 1}}), 1.0);
}

TEST(Rle, UnionEdgeCases) {
  EXPECT_EQ(Union({}), RleMask{});
  const RleMask a{2, 2, {0, 4}};
  const RleMask other_size{3, 3, {9}};
  EXPECT_EQ(Union({a, other_size}), a);
  EXPECT_EQ(IntersectionArea(a, other_size), 0u);
  EXPECT_EQ(Iou(a, other_size), 0.0);
  EXPECT_EQ(Iou(EmptyMask(2, 2), EmptyMask(2, 2)), 0.0);
}

TEST(Rle, ValidateRejectsWrongSums) {
  EXPECT_TRUE(Validate(RleMask{3, 4, {2, 5, 4, 1}}).ok());
  const absl::Status s = Validate(RleMask{3, 4, {2, 5, 4}});
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("sum to 11, expected 12"));
  EXPECT_FALSE(Validate(RleMask{3, 4, {}}).ok());
  EXPECT_TRUE(Validate(RleMask{0, 0, {}}).ok());
  EXPECT_FALSE(Validate(RleMask{-1, 4, {}}).ok());
}

TEST(Rle, DecompressRejectsMalformedStrings) {
  struct Case {
    std::string text;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"25 L", "invalid character 0x20 at position 2"},
      {"2p", "invalid character 0x70 at position 1"},
      {std::string("2\x01", 2), "invalid character 0x01 at position 1"},
      {"2T", "truncated value at position 2"},  // 'T' has the continuation bit
      {"TTTTTTT3", "longer than 7 chunks"},
      {"0L", "outside [0, 2^32)"},         // count 1 = -4 (no delta before index 3)
      {"0000L", "count 4 at position 4"},  // -4 + counts[2] = -4 after the delta
  };
  for (const Case& c : cases) {
    absl::StatusOr<std::vector<uint32_t>> r = DecompressCounts(c.text);
    ASSERT_FALSE(r.ok()) << "'" << c.text << "'";
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << "'" << c.text << "'";
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(c.message)) << "'" << c.text << "'";
  }
}

}  // namespace
}  // namespace potamoi::data
