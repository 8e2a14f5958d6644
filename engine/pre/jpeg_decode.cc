#include "engine/pre/jpeg_decode.h"

#include <csetjmp>
#include <cstdio>
#include <string>
#include <vector>

// jpeglib.h needs size_t and FILE declared first.
#include <jerror.h>
#include <jpeglib.h>

#include "absl/strings/str_cat.h"
#include "data/image_read.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace potamoi::engine::pre {
namespace {

// libjpeg reports through these: a fatal error or a warning that means the data is
// damaged jumps back to the decode with the message; trace messages are dropped (libjpeg
// would print them on stderr).
struct ErrorManager {
  jpeg_error_mgr base;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

bool IsDamage(int code) {
  switch (code) {
    case JWRN_JPEG_EOF:        // the file ends before the image does
    case JWRN_HIT_MARKER:      // a scan cut short by a marker
    case JWRN_MUST_RESYNC:     // restart markers lost
    case JWRN_HUFF_BAD_CODE:   // entropy-coded data that decodes to nothing
    case JWRN_NOT_SEQUENTIAL:  // progressive scans out of order or missing
    case JWRN_BOGUS_PROGRESSION:
      return true;
    default:
      return false;
  }
}

[[noreturn]] void OnError(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<ErrorManager*>(cinfo->err);
  err->base.format_message(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

void OnMessage(j_common_ptr cinfo, int level) {
  if (level >= 0) return;  // trace
  auto* err = reinterpret_cast<ErrorManager*>(cinfo->err);
  if (!IsDamage(err->base.msg_code)) return;
  err->base.format_message(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

void OnOutput(j_common_ptr) {}

// The libjpeg part, free of objects with destructors: a longjmp out of it skips none.
// Returns false with err->message set on damage; *cmyk set (and nothing decoded) for a
// CMYK or YCCK file. `eoi_added`: the caller appended the end-of-image marker the file
// lacked, which only a single-scan file can do without: its one scan decoded without a
// warning is the whole image, where a progressive or multi-scan file may have lost scans.
bool Decode(std::span<const uint8_t> bytes, bool eoi_added, cv::Mat* rgb, bool* cmyk,
            ErrorManager* err) {
  jpeg_decompress_struct cinfo;
  cinfo.err = jpeg_std_error(&err->base);
  err->base.error_exit = OnError;
  err->base.emit_message = OnMessage;
  err->base.output_message = OnOutput;
  if (setjmp(err->jump)) {
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&cinfo, TRUE);
  if (eoi_added && (cinfo.progressive_mode || cinfo.comps_in_scan < cinfo.num_components)) {
    std::snprintf(err->message, sizeof(err->message),
                  "the file ends without its end-of-image marker, and a %s file may have lost "
                  "scans",
                  cinfo.progressive_mode ? "progressive" : "multi-scan");
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  *cmyk = cinfo.jpeg_color_space == JCS_CMYK || cinfo.jpeg_color_space == JCS_YCCK;
  cinfo.out_color_space = *cmyk ? JCS_CMYK : JCS_RGB;
  jpeg_start_decompress(&cinfo);
  if (static_cast<int>(cinfo.output_width) != rgb->cols ||
      static_cast<int>(cinfo.output_height) != rgb->rows) {
    std::snprintf(err->message, sizeof(err->message), "the frame header says %ux%u, expected %dx%d",
                  cinfo.output_width, cinfo.output_height, rgb->cols, rgb->rows);
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  // rgb is allocated for the header's size; a CMYK file is read into scratch rows (only
  // to check its data), one row at a time.
  if (*cmyk) {
    JSAMPARRAY row = (*cinfo.mem->alloc_sarray)(reinterpret_cast<j_common_ptr>(&cinfo), JPOOL_IMAGE,
                                                cinfo.output_width * 4, 1);
    while (cinfo.output_scanline < cinfo.output_height) jpeg_read_scanlines(&cinfo, row, 1);
  } else {
    while (cinfo.output_scanline < cinfo.output_height) {
      JSAMPROW row = rgb->ptr<uint8_t>(static_cast<int>(cinfo.output_scanline));
      jpeg_read_scanlines(&cinfo, &row, 1);
    }
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return true;
}

}  // namespace

absl::Status DecodeJpegRgb(std::span<const uint8_t> bytes, int width, int height, cv::Mat* rgb) {
  // Some cameras and encoders end the file without the end-of-image marker (FF D9):
  // decoded as is, libjpeg's source reports the end of data, which reads as truncation.
  // With the marker put back, a file cut inside its scan still hits the marker early and
  // is refused, while a complete one decodes clean.
  std::vector<uint8_t> with_eoi;
  const bool eoi_missing =
      bytes.size() < 2 || bytes[bytes.size() - 2] != 0xFF || bytes.back() != 0xD9;
  if (eoi_missing) {
    with_eoi.reserve(bytes.size() + 2);
    with_eoi.assign(bytes.begin(), bytes.end());
    with_eoi.push_back(0xFF);
    with_eoi.push_back(0xD9);
    bytes = with_eoi;
  }
  cv::Mat out(height, width, CV_8UC3);
  ErrorManager err;
  bool cmyk = false;
  if (!Decode(bytes, eoi_missing, &out, &cmyk, &err)) {
    return absl::InvalidArgumentError(absl::StrCat("image: corrupt JPEG data: ", err.message));
  }
  if (cmyk) {
    const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8UC1,
                      const_cast<uint8_t*>(bytes.data()));
    const cv::Mat bgr = cv::imdecode(buf, data::kImageReadFlags);
    if (bgr.empty()) return absl::InvalidArgumentError("image: corrupt JPEG data (CMYK)");
    cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
  }
  *rgb = std::move(out);
  return absl::OkStatus();
}

}  // namespace potamoi::engine::pre
