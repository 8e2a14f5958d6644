// The declared size of PNG and JPEG files, read from their headers without decoding.
#include "data/image_header.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace potamoi::data {
namespace {

using ::testing::HasSubstr;

std::string Be32(uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
          static_cast<char>(v)};
}

// Signature, then IHDR's length, type, width and height (the rest is not read).
std::string PngHeader(uint32_t width, uint32_t height) {
  return std::string("\x89PNG\r\n\x1a\n", 8) + Be32(13) + "IHDR" + Be32(width) + Be32(height);
}

// SOI, an APP0 segment of 16 bytes, then SOF0: length, precision, height, width.
std::string JpegHeader(uint16_t width, uint16_t height) {
  std::string s = "\xFF\xD8\xFF\xE0";
  s += std::string("\x00\x10", 2) + std::string(14, 'j');
  s += "\xFF\xC0";
  s += std::string("\x00\x11\x08", 3);
  s += {static_cast<char>(height >> 8), static_cast<char>(height), static_cast<char>(width >> 8),
        static_cast<char>(width)};
  return s;
}

TEST(ImageHeader, ReadsPngAndJpegSizes) {
  int w = 0, h = 0;
  ASSERT_TRUE(ReadImageHeaderSize(PngHeader(20000, 20000), &w, &h).ok());
  EXPECT_EQ(w, 20000);
  EXPECT_EQ(h, 20000);
  ASSERT_TRUE(ReadImageHeaderSize(JpegHeader(1920, 1080), &w, &h).ok());
  EXPECT_EQ(w, 1920);
  EXPECT_EQ(h, 1080);
  EXPECT_TRUE(HasPngOrJpegSignature(PngHeader(1, 1)));
  EXPECT_TRUE(HasPngOrJpegSignature(JpegHeader(1, 1)));
}

TEST(ImageHeader, RefusesOtherAndTruncatedFiles) {
  int w = 0, h = 0;
  EXPECT_FALSE(HasPngOrJpegSignature("GIF89a"));
  EXPECT_FALSE(HasPngOrJpegSignature(""));
  EXPECT_THAT(std::string(ReadImageHeaderSize("GIF89a", &w, &h).message()),
              HasSubstr("unknown format"));
  EXPECT_THAT(std::string(ReadImageHeaderSize(PngHeader(4, 4).substr(0, 20), &w, &h).message()),
              HasSubstr("IHDR"));
  EXPECT_THAT(std::string(ReadImageHeaderSize(JpegHeader(4, 4).substr(0, 10), &w, &h).message()),
              HasSubstr("without a frame header"));
  EXPECT_THAT(std::string(ReadImageHeaderSize(PngHeader(0x80000000u, 1), &w, &h).message()),
              HasSubstr("PNG declares"));
}

}  // namespace
}  // namespace potamoi::data
