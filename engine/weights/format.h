// The Potamoi model file: safetensors with Potamoi metadata ("potamoi-1").
//
// LAYOUT
//   bytes [0, 8)         header_size: unsigned 64-bit little-endian integer N.
//   bytes [8, 8 + N)     header: a UTF-8 JSON object (may be right-padded with spaces).
//   bytes [8 + N, EOF)   data blob: the raw tensor bytes, little-endian, row-major.
//
// HEADER
//   The JSON object maps each tensor name to
//       {"dtype": "F32" | "F16" | "BF16" | "U8", "shape": [d0, d1, ...],
//        "data_offsets": [begin, end]}
//   where begin/end are byte offsets into the data blob (not the file), begin <= end,
//   end - begin == product(shape) * sizeof(dtype), and no two tensors' byte ranges overlap.
//   A shape of [] is a scalar (one element). Other dtypes (I64, F64, ...) are rejected.
//   The optional key "__metadata__" maps strings to strings. Potamoi files carry:
//       "format"  : "potamoi-1"            (required; anything else is rejected)
//       "config"  : the model configuration as a JSON string (engine/model/config.h)
//       "version" : free-form version of the weights (e.g. a training run id)
//       "name"    : the model's name (e.g. "potamoi-nano")
//
// TENSORS
//   Names are the state_dict names of tools/reference's inference-form model
//   (potamoi_ref/infer.py, documented in docs/model-format.md), e.g.
//   "img.stages.1.blocks.0.ffn.fc1.weight". Convolutions use PyTorch layouts
//   ([out, in/groups, kh, kw]; ConvTranspose2d [in, out, kh, kw]); Linear weights are
//   [out, in]. The tokenizer's SentencePiece model is embedded as the U8 tensor
//   "tokenizer.model" (its bytes, shape [size]).
//   F16/BF16 tensors are converted to F32 when the file is opened; F32 tensors are used in
//   place from the file's bytes (read into memory, not mapped) when 4-byte aligned (copied
//   otherwise).
//
// VALIDATION (engine/weights/reader.h)
//   DataLoss: file shorter than 8 bytes, header_size beyond the file or over 100 MB,
//   header not JSON / not an object, an entry without dtype/shape/data_offsets, a bad
//   dtype, negative or non-integer dims, offsets out of range or overlapping, a byte size
//   that disagrees with the shape, metadata values that are not strings, a missing or
//   foreign "format". Every message names the tensor and shows expected vs. got.
//   InvalidArgument (by the model builder): a tensor missing, of the wrong shape or
//   dtype, or present but unused by the configuration.
#pragma once

#include <cstddef>
#include <cstdint>

namespace potamoi::engine::weights {

inline constexpr char kFormat[] = "potamoi-1";
inline constexpr char kMetadataKey[] = "__metadata__";
inline constexpr char kMetaFormat[] = "format";
inline constexpr char kMetaConfig[] = "config";
inline constexpr char kMetaVersion[] = "version";
inline constexpr char kMetaName[] = "name";
inline constexpr char kTokenizerTensor[] = "tokenizer.model";
inline constexpr uint64_t kMaxHeaderBytes = 100u << 20;

enum class DType { kF32, kF16, kBF16, kU8 };

inline size_t DTypeSize(DType t) {
  switch (t) {
    case DType::kF32:
      return 4;
    case DType::kF16:
    case DType::kBF16:
      return 2;
    case DType::kU8:
      return 1;
  }
  return 0;
}

inline const char* DTypeName(DType t) {
  switch (t) {
    case DType::kF32:
      return "F32";
    case DType::kF16:
      return "F16";
    case DType::kBF16:
      return "BF16";
    case DType::kU8:
      return "U8";
  }
  return "?";
}

// IEEE half -> float, exact (subnormals, inf and NaN included).
inline float HalfToFloat(uint16_t h) {
  const uint32_t sign = static_cast<uint32_t>(h & 0x8000u) << 16;
  uint32_t exp = (h >> 10) & 0x1f, mant = h & 0x3ffu, bits;
  if (exp == 0) {
    if (mant == 0) {
      bits = sign;
    } else {  // subnormal: normalise
      exp = 127 - 15 + 1;
      while ((mant & 0x400u) == 0) {
        mant <<= 1;
        --exp;
      }
      bits = sign | (exp << 23) | ((mant & 0x3ffu) << 13);
    }
  } else if (exp == 31) {
    bits = sign | 0x7f800000u | (mant << 13);
  } else {
    bits = sign | ((exp + 127 - 15) << 23) | (mant << 13);
  }
  float f;
  __builtin_memcpy(&f, &bits, 4);
  return f;
}

inline float BFloat16ToFloat(uint16_t h) {
  const uint32_t bits = static_cast<uint32_t>(h) << 16;
  float f;
  __builtin_memcpy(&f, &bits, 4);
  return f;
}

}  // namespace potamoi::engine::weights
