#include "engine/pre/jpeg_decode.h"

#include <csetjmp>
#include <cstdio>
#include <string>

// jpeglib.h needs size_t and FILE declared first; jerror.h needs jpeglib.h's jconfig.h
// first (it names the arithmetic-coding codes only where that is supported).
// clang-format off
#include <jpeglib.h>
#include <jerror.h>
// clang-format on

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

// The file, whole in memory. At its end the source hands libjpeg an end-of-image marker,
// as jpeg_mem_src does, but without the warning "Premature end of JPEG file", and notes
// that it did: some cameras write no end marker, and a single-scan Huffman file cut
// inside its scan still hits this marker while it needs bits (JWRN_HIT_MARKER), so
// whether the rest was complete is decided after the decode (Decode).
struct Source {
  jpeg_source_mgr base;
  bool ran_out;
};

const JOCTET kEndOfImage[2] = {0xFF, JPEG_EOI};

void InitSource(j_decompress_ptr) {}
void TermSource(j_decompress_ptr) {}

boolean FillInput(j_decompress_ptr cinfo) {
  auto* src = reinterpret_cast<Source*>(cinfo->src);
  src->ran_out = true;
  src->base.next_input_byte = kEndOfImage;
  src->base.bytes_in_buffer = sizeof(kEndOfImage);
  return TRUE;
}

void SkipInput(j_decompress_ptr cinfo, long count) {
  if (count <= 0) return;
  auto* src = reinterpret_cast<Source*>(cinfo->src);
  if (static_cast<unsigned long>(count) >= src->base.bytes_in_buffer) {
    FillInput(cinfo);  // a segment longer than the file: the file ends here
    return;
  }
  src->base.next_input_byte += count;
  src->base.bytes_in_buffer -= static_cast<size_t>(count);
}

void UseSource(j_decompress_ptr cinfo, Source* src, std::span<const uint8_t> bytes) {
  src->base.next_input_byte = bytes.data();
  src->base.bytes_in_buffer = bytes.size();
  src->base.init_source = InitSource;
  src->base.fill_input_buffer = FillInput;
  src->base.skip_input_data = SkipInput;
  src->base.resync_to_restart = jpeg_resync_to_restart;
  src->base.term_source = TermSource;
  src->ran_out = false;
  cinfo->src = &src->base;
}

bool RanOut(j_common_ptr cinfo) {
  const auto* d = reinterpret_cast<j_decompress_ptr>(cinfo);
  return d->src != nullptr && reinterpret_cast<const Source*>(d->src)->ran_out;
}

bool IsDamage(int code, bool ran_out, bool arithmetic) {
  // Bytes skipped before the marker the source made up: the file was cut and padded
  // (zeros decode as valid Huffman codes, so only the padding left over shows). Before a
  // real marker they are harmless padding some Huffman encoders write; in an
  // arithmetic-coded scan they mean its decoder finished early on corrupt data.
  if (code == JWRN_EXTRANEOUS_DATA) return ran_out || arithmetic;
  switch (code) {
    case JWRN_JPEG_EOF:        // the file ends before the image does
    case JWRN_HIT_MARKER:      // a scan cut short by a marker
    case JWRN_MUST_RESYNC:     // restart markers lost
    case JWRN_HUFF_BAD_CODE:   // entropy-coded data that decodes to nothing
    case JWRN_ARITH_BAD_CODE:  // the same in arithmetic coding (the rest of the scan is grey)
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
  const bool arithmetic =
      cinfo->is_decompressor != 0 && reinterpret_cast<j_decompress_ptr>(cinfo)->arith_code != 0;
  if (!IsDamage(err->base.msg_code, RanOut(cinfo), arithmetic)) return;
  err->base.format_message(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

void OnOutput(j_common_ptr) {}

// Each progressive scan is a pass over the whole coefficient buffer: a small file of
// thousands of (valid) refinement scans costs seconds of a worker that no deadline
// interrupts. Encoders write about 10; libjpeg-turbo's own limit for untrusted files
// (djpeg -maxscans, TJFLAG_LIMITSCANS) is 500.
constexpr int kMaxScans = 500;

void OnProgress(j_common_ptr cinfo) {
  if (cinfo->is_decompressor == 0) return;
  const auto* d = reinterpret_cast<j_decompress_ptr>(cinfo);
  if (d->input_scan_number <= kMaxScans) return;
  auto* err = reinterpret_cast<ErrorManager*>(cinfo->err);
  std::snprintf(err->message, sizeof(err->message),
                "more than %d scans, the limit for untrusted files", kMaxScans);
  std::longjmp(err->jump, 1);
}

// The libjpeg part, free of objects with destructors: a longjmp out of it skips none.
// Returns false with err->message set on damage; *cmyk set (and nothing decoded) for a
// CMYK or YCCK file.
bool Decode(std::span<const uint8_t> bytes, cv::Mat* rgb, bool* cmyk, ErrorManager* err) {
  jpeg_decompress_struct cinfo;
  Source source;
  jpeg_progress_mgr progress{};
  progress.progress_monitor = OnProgress;
  cinfo.err = jpeg_std_error(&err->base);
  err->base.error_exit = OnError;
  err->base.emit_message = OnMessage;
  err->base.output_message = OnOutput;
  if (setjmp(err->jump)) {
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_create_decompress(&cinfo);
  cinfo.progress = &progress;
  UseSource(&cinfo, &source, bytes);
  jpeg_read_header(&cinfo, TRUE);
  const bool multi_scan = jpeg_has_multiple_scans(&cinfo);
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
  // Without its end marker only a single-scan Huffman file is known whole: a progressive
  // or multi-scan one cut between scans is a valid coarser image, and arithmetic decoding
  // reads a marker in the data as zeros without a warning.
  const bool known_whole = !source.ran_out || !(multi_scan || cinfo.arith_code);
  if (!known_whole) {
    std::snprintf(err->message, sizeof(err->message),
                  "the file ends without its end-of-image marker, which a %s file cut short "
                  "also does",
                  cinfo.progressive_mode ? "progressive"
                  : multi_scan           ? "multi-scan"
                                         : "arithmetic-coded");
  }
  jpeg_destroy_decompress(&cinfo);
  return known_whole;
}

}  // namespace

absl::Status DecodeJpegRgb(std::span<const uint8_t> bytes, int width, int height, cv::Mat* rgb) {
  cv::Mat out(height, width, CV_8UC3);
  ErrorManager err;
  bool cmyk = false;
  if (!Decode(bytes, &out, &cmyk, &err)) {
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
