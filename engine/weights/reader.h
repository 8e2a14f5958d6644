// WeightFile: a validated Potamoi .safetensors file, read into memory (format: format.h).
//
//   POTAMOI_ASSIGN_OR_RETURN(auto file, WeightFile::Open(path));
//   const std::string& config = file->metadata().at("config");
//   POTAMOI_ASSIGN_OR_RETURN(WeightTensor w, file->Float("txt.embd_proj.weight", {64, 32}));
//
// Open() checks the whole header (DataLoss on any corruption, see format.h) and converts
// F16/BF16 tensors to F32. Accessors check name, dtype and shape (InvalidArgument naming
// the tensor, expected vs. got) and record which tensors were used, so the model builder
// can reject files with tensors its configuration does not use (CheckAllUsed).
//
// Immutable after Open except for the used-set (mutable, for the single-threaded builder):
// concurrent reads of tensor data are safe; accessor calls are not thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/tensor/shape.h"
#include "engine/weights/format.h"

namespace potamoi::engine {

struct WeightTensor {
  std::string_view name;
  Shape shape;
  std::span<const float> data;  // numel floats, valid while the WeightFile lives
};

class WeightFile {
 public:
  struct Entry {
    weights::DType dtype = weights::DType::kF32;
    std::vector<int64_t> dims;
    uint64_t begin = 0, end = 0;  // offsets in the data blob
    std::span<const float> f32;   // F32 view (of the file's bytes, or converted); empty for U8
  };

  static absl::StatusOr<std::unique_ptr<WeightFile>> Open(const std::string& path);
  // For tests and tools: validates an in-memory file image (copied).
  static absl::StatusOr<std::unique_ptr<WeightFile>> FromBytes(std::span<const uint8_t> bytes,
                                                               const std::string& label);
  ~WeightFile();

  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  const std::map<std::string, Entry>& entries() const { return entries_; }
  bool Has(const std::string& name) const { return entries_.count(name) > 0; }

  // F32/F16/BF16 tensor `name` with shape `expected`. InvalidArgument if missing, U8, of
  // another shape, or holding a NaN or infinity. Marks it used.
  absl::StatusOr<WeightTensor> Float(const std::string& name, const Shape& expected) const;
  // As Float without a shape check.
  absl::StatusOr<WeightTensor> FloatAnyShape(const std::string& name) const;
  // U8 tensor bytes. InvalidArgument if missing or not U8. Marks it used.
  absl::StatusOr<std::span<const uint8_t>> Bytes(const std::string& name) const;

  // InvalidArgument listing (up to 10) tensors never fetched.
  absl::Status CheckAllUsed() const;

 private:
  WeightFile() = default;
  absl::Status Parse(const std::string& label);

  std::string owned_bytes_;  // the file, read whole (data::ReadFile); freed with the WeightFile
  std::span<const uint8_t> blob_;  // the data blob
  std::map<std::string, std::string> metadata_;
  std::map<std::string, Entry> entries_;
  std::vector<std::vector<float>> converted_;  // storage of converted tensors
  mutable std::set<std::string> used_;
};

}  // namespace potamoi::engine
