// What the first bytes of an encoded image say, without decoding it: whether it is a PNG
// or a JPEG (the formats the engine decodes) and the size its header declares. The
// engine checks the size before decoding (a small file can declare billions of pixels),
// the server refuses other formats on arrival, and the client learns a file's size.
//
//   int w, h;
//   if (absl::Status s = ReadImageHeaderSize(bytes, &w, &h); !s.ok()) return s;
//
// Thread-safe: pure functions.
#pragma once

#include <string_view>

#include "absl/status/status.h"

namespace potamoi::data {

// Whether `bytes` start with a PNG signature or a JPEG start-of-image marker.
bool HasPngOrJpegSignature(std::string_view bytes);

// Width and height declared by a JPEG (SOFn marker) or PNG (IHDR) header; InvalidArgument
// when the bytes are neither or the header is truncated.
absl::Status ReadImageHeaderSize(std::string_view bytes, int* width, int* height);

}  // namespace potamoi::data
