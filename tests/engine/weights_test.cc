#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "engine/weights/reader.h"
#include "engine/weights/writer.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace potamoi::engine {
namespace {

using ::testing::HasSubstr;

std::vector<uint8_t> RawFile(const std::string& header, size_t blob_bytes,
                             uint64_t header_size_override = 0) {
  std::vector<uint8_t> out;
  out.reserve(8 + header.size() + blob_bytes);
  const uint64_t n = header_size_override ? header_size_override : header.size();
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>(n >> (8 * i)));
  out.insert(out.end(), header.begin(), header.end());
  out.resize(out.size() + blob_bytes, 0);
  return out;
}

const char* kMeta = R"("__metadata__":{"format":"potamoi-1"})";

absl::Status OpenRaw(const std::string& header, size_t blob = 64, uint64_t override_size = 0) {
  auto f = WeightFile::FromBytes(RawFile(header, blob, override_size), "test.safetensors");
  return f.status();
}

WeightWriter BasicWriter() {
  WeightWriter w;
  w.SetMetadata("format", "potamoi-1");
  w.SetMetadata("name", "potamoi-test");
  w.SetMetadata("version", "7");
  w.SetMetadata("config", "{\"a\":1}");
  const std::vector<float> a = {1, 2, 3, 4, 5, 6};
  w.AddF32("a.weight", {2, 3}, a);
  const std::vector<uint16_t> h = {FloatToHalf(0.5f), FloatToHalf(-2.0f), FloatToHalf(65504.0f),
                                   FloatToHalf(1e-7f)};
  w.AddF16("b.half", {4}, h);
  const std::vector<uint8_t> tok = {'s', 'p', 'm', 0, 7};
  w.AddU8("tokenizer.model", tok);
  return w;
}

TEST(WeightFile, RoundTripsF32F16U8AndMetadata) {
  auto f = WeightFile::FromBytes(BasicWriter().Serialize(), "mem");
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ((*f)->metadata().at("name"), "potamoi-test");
  EXPECT_EQ((*f)->metadata().at("version"), "7");
  EXPECT_EQ((*f)->metadata().at("config"), "{\"a\":1}");
  auto a = (*f)->Float("a.weight", {2, 3});
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(std::vector<float>(a->data.begin(), a->data.end()),
            (std::vector<float>{1, 2, 3, 4, 5, 6}));
  auto b = (*f)->Float("b.half", {4});
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->data[0], 0.5f);
  EXPECT_EQ(b->data[1], -2.0f);
  EXPECT_EQ(b->data[2], 65504.0f);
  EXPECT_EQ(b->data[3], std::ldexp(1.0f, -23));  // 1e-7 rounds to the subnormal half 2 * 2^-24
  auto tok = (*f)->Bytes("tokenizer.model");
  ASSERT_TRUE(tok.ok()) << tok.status();
  EXPECT_EQ(std::vector<uint8_t>(tok->begin(), tok->end()),
            (std::vector<uint8_t>{'s', 'p', 'm', 0, 7}));
  EXPECT_TRUE((*f)->CheckAllUsed().ok());
}

TEST(WeightFile, OpensFromDiskWithMmap) {
  const std::string path = ::testing::TempDir() + "/weights_roundtrip.safetensors";
  ASSERT_TRUE(BasicWriter().WriteFile(path).ok());
  auto f = WeightFile::Open(path);
  ASSERT_TRUE(f.ok()) << f.status();
  auto a = (*f)->Float("a.weight", {2, 3});
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->data[5], 6.0f);
}

TEST(WeightFile, HalfConversionIsExactForAllFiniteHalves) {
  for (uint32_t h = 0; h < 0x10000; ++h) {
    const float f = weights::HalfToFloat(static_cast<uint16_t>(h));
    if (std::isnan(f)) continue;
    ASSERT_EQ(FloatToHalf(f), h) << "half 0x" << std::hex << h;
  }
}

TEST(WeightFile, MissingFileIsNotFound) {
  EXPECT_EQ(WeightFile::Open("/nonexistent/model.safetensors").status().code(),
            absl::StatusCode::kNotFound);
}

TEST(WeightFile, AccessorErrorsNameTheTensor) {
  auto f = WeightFile::FromBytes(BasicWriter().Serialize(), "mem");
  ASSERT_TRUE(f.ok());
  auto missing = (*f)->Float("nope.weight", {1});
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(missing.status().message()), HasSubstr("nope.weight"));
  auto shape = (*f)->Float("a.weight", {3, 2});
  EXPECT_EQ(shape.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(shape.status().message()), HasSubstr("expected [3, 2], got [2, 3]"));
  EXPECT_EQ((*f)->Float("tokenizer.model", {5}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ((*f)->Bytes("a.weight").status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(WeightFile, NonFiniteWeightsAreRefusedNamingTheTensor) {
  WeightWriter w;
  w.SetMetadata("format", "potamoi-1");
  const std::vector<float> values = {1, 2, std::numeric_limits<float>::quiet_NaN()};
  w.AddF32("bad.weight", {3}, values);
  w.AddF16("inf.half", {2}, std::vector<uint16_t>{FloatToHalf(1.0f), 0x7C00});  // +inf
  auto f = WeightFile::FromBytes(w.Serialize(), "mem");
  ASSERT_TRUE(f.ok()) << f.status();
  const absl::Status nan = (*f)->Float("bad.weight", {3}).status();
  EXPECT_EQ(nan.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(nan.message()), HasSubstr("'bad.weight': value 2 is nan"));
  EXPECT_THAT(std::string((*f)->FloatAnyShape("inf.half").status().message()),
              HasSubstr("'inf.half': value 1 is inf"));
}

TEST(WeightFile, ReportsUnusedTensors) {
  auto f = WeightFile::FromBytes(BasicWriter().Serialize(), "mem");
  ASSERT_TRUE(f.ok());
  ASSERT_TRUE((*f)->Float("a.weight", {2, 3}).ok());
  const absl::Status s = (*f)->CheckAllUsed();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("'b.half'"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("'tokenizer.model'"));
}

// One enumerated corrupt file per validation branch (DataLoss).
struct CorruptCase {
  const char* name;
  std::string header;
  size_t blob;
  uint64_t size_override;
  const char* message;
};

class CorruptFile : public ::testing::TestWithParam<CorruptCase> {};

TEST_P(CorruptFile, IsDataLoss) {
  const CorruptCase& c = GetParam();
  const absl::Status s = OpenRaw(c.header, c.blob, c.size_override);
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss) << s;
  EXPECT_THAT(std::string(s.message()), HasSubstr(c.message)) << s;
}

const std::string M = kMeta;
INSTANTIATE_TEST_SUITE_P(
    Weights, CorruptFile,
    ::testing::Values(
        CorruptCase{"truncated_header", "{" + M + "}", 0, 4096, "truncated header"},
        CorruptCase{"huge_header", "{}", 0, uint64_t{1} << 40, "exceeds the limit"},
        CorruptCase{"bad_json", "{\"a\": [1, 2", 0, 0, "not valid JSON"},
        CorruptCase{"not_object", "[1, 2, 3]", 0, 0, "not a JSON object"},
        CorruptCase{"entry_not_object", "{" + M + ",\"x\":5}", 0, 0,
                    "tensor 'x': entry is not an object"},
        CorruptCase{"missing_field", "{" + M + ",\"x\":{\"dtype\":\"F32\",\"shape\":[1]}}", 8, 0,
                    "tensor 'x': entry needs dtype"},
        CorruptCase{"bad_dtype",
                    "{" + M + ",\"x\":{\"dtype\":\"I64\",\"shape\":[1],\"data_offsets\":[0,8]}}", 8,
                    0, "unsupported dtype 'I64'"},
        CorruptCase{"negative_dim",
                    "{" + M + ",\"x\":{\"dtype\":\"F32\",\"shape\":[-1],\"data_offsets\":[0,4]}}",
                    8, 0, "non-negative integers"},
        CorruptCase{
            "rank_too_high",
            "{" + M + ",\"x\":{\"dtype\":\"F32\",\"shape\":[1,1,1,1,1],\"data_offsets\":[0,4]}}", 8,
            0, "rank 5 > 4"},
        CorruptCase{"out_of_range",
                    "{" + M + ",\"x\":{\"dtype\":\"F32\",\"shape\":[4],\"data_offsets\":[0,16]}}",
                    8, 0, "out of range: data blob has 8 bytes"},
        CorruptCase{"begin_after_end",
                    "{" + M + ",\"x\":{\"dtype\":\"F32\",\"shape\":[0],\"data_offsets\":[8,4]}}", 8,
                    0, "begin 8 > end 4"},
        CorruptCase{"size_mismatch",
                    "{" + M + ",\"x\":{\"dtype\":\"F32\",\"shape\":[3],\"data_offsets\":[0,8]}}", 8,
                    0, "needs 12 bytes, data_offsets give 8"},
        CorruptCase{"overlap",
                    "{" + M +
                        ",\"x\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8]},"
                        "\"y\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[4,12]}}",
                    16, 0, "overlap"},
        CorruptCase{"metadata_not_string", "{\"__metadata__\":{\"format\":\"potamoi-1\",\"v\":3}}",
                    0, 0, "'v': expected a string"},
        CorruptCase{"no_format", "{\"__metadata__\":{\"name\":\"x\"}}", 0, 0, "has no 'format'"},
        CorruptCase{"foreign_format", "{\"__metadata__\":{\"format\":\"pt\"}}", 0, 0,
                    "expected 'potamoi-1', got 'pt'"}),
    [](const ::testing::TestParamInfo<CorruptCase>& info) { return std::string(info.param.name); });

// The header is untrusted: a value nested 100,000 deep is refused with a short message
// (quoting it in full recursed once per level and overflowed the stack).
TEST(WeightFile, DeeplyNestedValueIsDataLossWithAShortMessage) {
  const int depth = 100'000;
  const std::string nested = std::string(depth, '[') + std::string(depth, ']');
  for (const std::string& header :
       {"{" + M + ",\"x\":{\"dtype\":\"F32\",\"shape\":" + nested + ",\"data_offsets\":[0,0]}}",
        "{\"__metadata__\":{\"format\":\"potamoi-1\",\"v\":" + nested + "}}"}) {
    const absl::Status s = OpenRaw(header);
    EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss) << s.message().substr(0, 200);
    EXPECT_THAT(std::string(s.message()), HasSubstr("a list of 1 entries, nested"));
    EXPECT_LT(s.message().size(), 300u);
  }
}

TEST(WeightFile, TooShortIsDataLoss) {
  const std::vector<uint8_t> bytes = {1, 2, 3};
  EXPECT_EQ(WeightFile::FromBytes(bytes, "short").status().code(), absl::StatusCode::kDataLoss);
}

TEST(WeightFile, UnalignedF32IsCopied) {
  // U8 of 1 byte at offset 0, F32 at offset 1 (unaligned; valid safetensors).
  const std::string header = "{" + M +
                             ",\"u\":{\"dtype\":\"U8\",\"shape\":[1],\"data_offsets\":[0,1]},"
                             "\"f\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[1,5]}}";
  std::string padded = header;
  while ((padded.size() + 8) % 8) padded.push_back(' ');
  std::vector<uint8_t> bytes = RawFile(padded, 8);
  const float v = 3.25f;
  std::memcpy(bytes.data() + 8 + padded.size() + 1, &v, 4);
  auto f = WeightFile::FromBytes(bytes, "unaligned");
  ASSERT_TRUE(f.ok()) << f.status();
  auto t = (*f)->Float("f", {1});
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->data[0], 3.25f);
}

}  // namespace
}  // namespace potamoi::engine
