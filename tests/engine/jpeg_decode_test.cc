// The engine's own JPEG decoding (engine/pre/jpeg_decode.h, through DecodeImage): OpenCV's
// pixels for good files, InvalidArgument for damaged ones that OpenCV answers with grey.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

// jpeglib.h needs size_t and FILE declared first; jerror.h needs jpeglib.h's jconfig.h
// first (it names the arithmetic-coding codes only where that is supported).
// clang-format off
#include <jpeglib.h>
#include <jerror.h>
// clang-format on

#include "engine/pre/image_decode.h"
#include "gtest/gtest.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace potamoi::engine::pre {
namespace {

cv::Mat Scene(int h, int w, int seed) {
  cv::Mat img(h, w, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(5, 5), 0);
  cv::rectangle(img, cv::Rect(w / 4, h / 3, w / 3, h / 4), cv::Scalar(20, 40, 230), -1);
  return img;
}

std::vector<uint8_t> Encode(const cv::Mat& img, std::vector<int> params = {}) {
  std::vector<uint8_t> out;
  EXPECT_TRUE(cv::imencode(".jpg", img, out, params));
  return out;
}

absl::Status Decode(const std::vector<uint8_t>& bytes, cv::Mat* rgb) {
  return DecodeImage({PixelFormat::kEncoded, bytes}, 1 << 24, rgb);
}

// What OpenCV makes of the same bytes, in RGB.
cv::Mat OpenCvRgb(const std::vector<uint8_t>& bytes) {
  cv::Mat bgr = cv::imdecode(bytes, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION), rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

// What OpenCV cannot write, through libjpeg: a CMYK JPEG (Adobe's kind; `components` 4,
// JCS_CMYK), an arithmetic-coded one, or one with its own progressive scan script.
std::vector<uint8_t> EncodeLibjpeg(int h, int w, int components, J_COLOR_SPACE space,
                                   bool arithmetic,
                                   const std::vector<jpeg_scan_info>* scans = nullptr) {
  jpeg_compress_struct c;
  jpeg_error_mgr err;
  c.err = jpeg_std_error(&err);
  jpeg_create_compress(&c);
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&c, &buf, &size);
  c.image_width = w;
  c.image_height = h;
  c.input_components = components;
  c.in_color_space = space;
  jpeg_set_defaults(&c);
  c.arith_code = arithmetic ? TRUE : FALSE;
  if (scans != nullptr) {
    c.scan_info = scans->data();
    c.num_scans = static_cast<int>(scans->size());
  }
  jpeg_start_compress(&c, TRUE);
  std::vector<uint8_t> row(static_cast<size_t>(w) * components);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int k = 0; k < components; ++k)
        row[x * components + k] = static_cast<uint8_t>((x * 7 + y * 3 + k * 60) % 256);
    }
    JSAMPROW p = row.data();
    jpeg_write_scanlines(&c, &p, 1);
  }
  jpeg_finish_compress(&c);
  jpeg_destroy_compress(&c);
  std::vector<uint8_t> out(buf, buf + size);
  std::free(buf);
  return out;
}

TEST(JpegDecode, PixelsAreOpenCvs) {
  const cv::Mat scene = Scene(37, 53, 1), wide = Scene(90, 160, 2);
  cv::Mat gray;
  cv::cvtColor(wide, gray, cv::COLOR_BGR2GRAY);
  const std::vector<std::vector<uint8_t>> files = {
      Encode(scene),
      Encode(wide, {cv::IMWRITE_JPEG_QUALITY, 50}),
      Encode(wide, {cv::IMWRITE_JPEG_QUALITY, 98}),
      Encode(wide, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}),
      Encode(wide, {cv::IMWRITE_JPEG_OPTIMIZE, 1}),
      Encode(wide, {cv::IMWRITE_JPEG_RST_INTERVAL, 2}),
      Encode(gray),
      EncodeLibjpeg(24, 40, 4, JCS_CMYK, false),
      EncodeLibjpeg(32, 48, 3, JCS_RGB, true),
  };
  for (size_t i = 0; i < files.size(); ++i) {
    cv::Mat rgb;
    ASSERT_TRUE(Decode(files[i], &rgb).ok()) << "file " << i;
    const cv::Mat want = OpenCvRgb(files[i]);
    ASSERT_EQ(rgb.size(), want.size()) << "file " << i;
    ASSERT_EQ(rgb.type(), CV_8UC3);
    EXPECT_EQ(cv::norm(rgb, want, cv::NORM_INF), 0) << "file " << i;
  }
}

TEST(JpegDecode, TruncatedFilesAreCorrupt) {
  const std::vector<uint8_t> good = Encode(Scene(120, 200, 3));
  // The scan starts after the last SOS marker's header.
  size_t scan = 0;
  for (size_t i = 0; i + 1 < good.size(); ++i) {
    if (good[i] == 0xFF && good[i + 1] == 0xDA) scan = i;
  }
  ASSERT_GT(scan, 0u);
  for (size_t keep : {scan + 20, good.size() / 4, good.size() / 2, good.size() - 40}) {
    const std::vector<uint8_t> cut(good.begin(), good.begin() + keep);
    ASSERT_FALSE(OpenCvRgb(cut).empty()) << "OpenCV decodes it, or this test proves nothing";
    cv::Mat rgb;
    const absl::Status s = Decode(cut, &rgb);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << keep << " of " << good.size();
    EXPECT_NE(s.message().find("image: corrupt JPEG data: "), std::string::npos) << s;
  }
}

TEST(JpegDecode, AHeaderLargerThanItsDataIsCorrupt) {
  std::vector<uint8_t> jpg = Encode(Scene(48, 64, 4));
  size_t sof = 0;
  for (size_t i = 0; i + 9 < jpg.size(); ++i) {
    if (jpg[i] == 0xFF && jpg[i + 1] == 0xC0) sof = i;
  }
  ASSERT_GT(sof, 0u);
  jpg[sof + 5] = 0x01;  // height 48 -> 256 + 48
  cv::Mat rgb;
  EXPECT_EQ(Decode(jpg, &rgb).code(), absl::StatusCode::kInvalidArgument);
}

TEST(JpegDecode, BytesAfterTheEndAreIgnored) {
  const std::vector<uint8_t> good = Encode(Scene(40, 60, 5));
  const cv::Mat want = OpenCvRgb(good);
  // Bytes after the end-of-image marker (padding some cameras write) are not read.
  std::vector<uint8_t> trailing = good;
  for (int i = 0; i < 100; ++i) trailing.push_back(static_cast<uint8_t>(i));
  cv::Mat rgb;
  ASSERT_TRUE(Decode(trailing, &rgb).ok());
  EXPECT_EQ(cv::norm(rgb, want, cv::NORM_INF), 0);
}

TEST(JpegDecode, ASingleScanFileWithoutItsEndMarkerDecodes) {
  // Some cameras write no end-of-image marker: the image is all there.
  const std::vector<uint8_t> good = Encode(Scene(40, 60, 5));
  const std::vector<uint8_t> no_eoi(good.begin(), good.end() - 2);
  cv::Mat rgb;
  ASSERT_TRUE(Decode(no_eoi, &rgb).ok());
  EXPECT_EQ(cv::norm(rgb, OpenCvRgb(good), cv::NORM_INF), 0);
  // Cut a byte or more further, into the scan, it is truncated.
  for (size_t lost = 1; lost <= 64; ++lost) {
    const std::vector<uint8_t> cut(good.begin(), good.end() - 2 - lost);
    EXPECT_EQ(Decode(cut, &rgb).code(), absl::StatusCode::kInvalidArgument) << lost;
  }
}

TEST(JpegDecode, ACutFilePaddedWithZerosIsCorrupt) {
  // Zeros decode as valid Huffman codes: the padding left over after the last block
  // gives the cut away (before a real marker such bytes are harmless).
  const std::vector<uint8_t> good = Encode(Scene(120, 200, 7));
  std::vector<uint8_t> padded(good.begin(), good.begin() + good.size() / 2);
  padded.resize(good.size() + 4096, 0);
  ASSERT_FALSE(OpenCvRgb(padded).empty()) << "OpenCV decodes it, or this test proves nothing";
  cv::Mat rgb;
  EXPECT_EQ(Decode(padded, &rgb).code(), absl::StatusCode::kInvalidArgument);
}

TEST(JpegDecode, AnArithmeticCodedFileWithoutItsEndMarkerIsCorrupt) {
  // Arithmetic decoding reads a marker met in the data as zeros, without a warning.
  const std::vector<uint8_t> good = EncodeLibjpeg(64, 96, 3, JCS_RGB, true);
  cv::Mat rgb;
  ASSERT_TRUE(Decode(good, &rgb).ok());
  for (size_t lost : {size_t{0}, size_t{1}, good.size() / 3}) {
    const std::vector<uint8_t> cut(good.begin(), good.end() - 2 - lost);
    const absl::Status s = Decode(cut, &rgb);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << lost;
    EXPECT_NE(s.message().find("arithmetic-coded"), std::string::npos) << s;
  }
}

// The warning codes plain libjpeg emits for `bytes` (what a decoder that only counts
// warnings, as OpenCV's, would see); empty when there are none. Fatal errors end it.
std::vector<int> LibjpegWarnings(const std::vector<uint8_t>& bytes) {
  struct Collect {
    jpeg_error_mgr base;
    std::vector<int> codes;
  } err;
  jpeg_decompress_struct d;
  d.err = jpeg_std_error(&err.base);
  err.base.emit_message = [](j_common_ptr c, int level) {
    if (level < 0) reinterpret_cast<Collect*>(c->err)->codes.push_back(c->err->msg_code);
  };
  err.base.error_exit = [](j_common_ptr c) { throw reinterpret_cast<Collect*>(c->err)->codes; };
  jpeg_create_decompress(&d);
  try {
    jpeg_mem_src(&d, bytes.data(), bytes.size());
    jpeg_read_header(&d, TRUE);
    d.out_color_space = JCS_RGB;
    jpeg_start_decompress(&d);
    std::vector<uint8_t> row(static_cast<size_t>(d.output_width) * 3);
    while (d.output_scanline < d.output_height) {
      JSAMPROW p = row.data();
      jpeg_read_scanlines(&d, &p, 1);
    }
    jpeg_finish_decompress(&d);
  } catch (const std::vector<int>&) {
    err.codes.push_back(-1);
  }
  jpeg_destroy_decompress(&d);
  return err.codes;
}

// In a Huffman file, bytes before the end marker are padding some encoders write: the
// image is whole, and decodes as OpenCV decodes it.
TEST(JpegDecode, HuffmanPaddingBeforeAMarkerIsNotDamage) {
  const std::vector<uint8_t> good = Encode(Scene(40, 56, 8));
  std::vector<uint8_t> padded(good.begin(), good.end() - 2);
  padded.insert(padded.end(), {0x12, 0x34, 0x56, 0xFF, 0xD9});
  ASSERT_EQ(LibjpegWarnings(padded), std::vector<int>{JWRN_EXTRANEOUS_DATA});
  cv::Mat rgb;
  ASSERT_TRUE(Decode(padded, &rgb).ok());
  EXPECT_EQ(cv::norm(rgb, OpenCvRgb(good), cv::NORM_INF), 0);
}

// Corrupt arithmetic-coded data makes libjpeg skip the rest of the scan (grey blocks) with
// a bad-code warning, or finish the scan early and skip what is left before the end
// marker; a review found both decoded as good frames.
TEST(JpegDecode, ABadArithmeticCodeIsCorrupt) {
  const std::vector<uint8_t> good = EncodeLibjpeg(64, 96, 3, JCS_RGB, true);
  size_t scan = 0;
  for (size_t i = 0; i + 1 < good.size(); ++i) {
    if (good[i] == 0xFF && good[i + 1] == 0xDA) scan = i;
  }
  ASSERT_GT(scan, 0u);
  int found = 0;
  for (size_t at = scan + 16; at + 2 < good.size() && found < 20; ++at) {
    std::vector<uint8_t> bad = good;
    bad[at] ^= 0x5A;
    if (bad[at] == 0xFF || bad[at - 1] == 0xFF) continue;  // not a marker
    // Only warnings the decoder lets pass but this one (extraneous bytes before the real
    // end marker: the arithmetic decoder stopped short of the scan's end).
    const std::vector<int> codes = LibjpegWarnings(bad);
    const bool only_these = !codes.empty() && std::all_of(codes.begin(), codes.end(), [](int c) {
      return c == JWRN_ARITH_BAD_CODE || c == JWRN_EXTRANEOUS_DATA;
    });
    if (!only_these) continue;
    ++found;
    cv::Mat rgb;
    EXPECT_EQ(Decode(bad, &rgb).code(), absl::StatusCode::kInvalidArgument) << at;
  }
  EXPECT_EQ(found, 20) << "too few byte flips gave only these warnings: the test proves little";
}

// A grey progressive file with `refinements` successive-approximation scans for each AC
// coefficient (1 + 63 * (refinements + 1) scans in all), valid JPEG.
std::vector<uint8_t> ManyScanFile(int refinements) {
  std::vector<jpeg_scan_info> scans;
  scans.push_back({1, {0}, 0, 0, 0, 0});
  for (int k = 1; k < 64; ++k) {
    scans.push_back({1, {0}, k, k, 0, refinements});
    for (int al = refinements; al > 0; --al) scans.push_back({1, {0}, k, k, al, al - 1});
  }
  return EncodeLibjpeg(32, 32, 1, JCS_GRAYSCALE, false, &scans);
}

// Thousands of valid scans cost a pass each: more than 500 are refused; a few decode.
TEST(JpegDecode, AFileOfTooManyScansIsRefused) {
  cv::Mat rgb;
  const std::vector<uint8_t> few = ManyScanFile(1);  // 127 scans
  ASSERT_TRUE(LibjpegWarnings(few).empty());
  EXPECT_TRUE(Decode(few, &rgb).ok());
  const std::vector<uint8_t> many = ManyScanFile(8);  // 568 scans
  ASSERT_TRUE(LibjpegWarnings(many).empty()) << "a valid file, or this test proves nothing";
  const absl::Status s = Decode(many, &rgb);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("more than 500 scans"), std::string::npos) << s;
}

TEST(JpegDecode, AProgressiveFileWithoutItsEndMarkerIsCorrupt) {
  // Cut at a scan's end, a progressive file is a valid coarser image: without the end
  // marker nothing tells a lost scan from a missing marker, so both are refused.
  const std::vector<uint8_t> good = Encode(Scene(48, 64, 6), {cv::IMWRITE_JPEG_PROGRESSIVE, 1});
  size_t last_scan = 0;
  for (size_t i = 0; i + 1 < good.size(); ++i) {
    if (good[i] == 0xFF && good[i + 1] == 0xDA) last_scan = i;
  }
  ASSERT_GT(last_scan, 0u);
  cv::Mat rgb;
  for (const std::vector<uint8_t>& cut :
       {std::vector<uint8_t>(good.begin(), good.end() - 2),
        std::vector<uint8_t>(good.begin(), good.begin() + last_scan)}) {
    const absl::Status s = Decode(cut, &rgb);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << cut.size();
    EXPECT_NE(s.message().find("progressive"), std::string::npos) << s;
  }
  // With its end marker and bytes after it, it decodes.
  std::vector<uint8_t> trailing = good;
  trailing.insert(trailing.end(), 64, 0);
  ASSERT_TRUE(Decode(trailing, &rgb).ok());
  EXPECT_EQ(cv::norm(rgb, OpenCvRgb(good), cv::NORM_INF), 0);
}

}  // namespace
}  // namespace potamoi::engine::pre
