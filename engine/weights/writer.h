// WeightWriter: builds a Potamoi .safetensors file image (format.h) in memory. Used by
// tests (round trips, corrupt-file cases) and tools; the production exporter is
// tools/reference/export.py.
//
//   WeightWriter w;
//   w.SetMetadata("format", "potamoi-1");
//   w.AddF32("a.weight", {2, 3}, values);
//   std::vector<uint8_t> bytes = w.Serialize();
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "engine/weights/format.h"

namespace potamoi::engine {

class WeightWriter {
 public:
  void SetMetadata(const std::string& key, const std::string& value) { metadata_[key] = value; }
  void AddF32(const std::string& name, std::vector<int64_t> dims, std::span<const float> values);
  void AddF16(const std::string& name, std::vector<int64_t> dims, std::span<const uint16_t> halves);
  void AddU8(const std::string& name, std::span<const uint8_t> bytes);

  // Header JSON (as written) and the whole file. Tensors are laid out in name order, each
  // 8-byte aligned; the header is space-padded to a multiple of 8.
  std::string HeaderJson() const;
  std::vector<uint8_t> Serialize() const;
  absl::Status WriteFile(const std::string& path) const;

 private:
  struct Item {
    weights::DType dtype;
    std::vector<int64_t> dims;
    std::vector<uint8_t> bytes;
  };
  std::map<std::string, std::string> metadata_;
  std::map<std::string, Item> items_;
};

// IEEE float -> half, round to nearest even (for tests).
uint16_t FloatToHalf(float f);

}  // namespace potamoi::engine
