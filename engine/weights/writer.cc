#include "engine/weights/writer.h"

#include <cstdio>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "nlohmann/json.hpp"

namespace potamoi::engine {

void WeightWriter::AddF32(const std::string& name, std::vector<int64_t> dims,
                          std::span<const float> values) {
  Item it{weights::DType::kF32, std::move(dims), std::vector<uint8_t>(values.size() * 4)};
  std::memcpy(it.bytes.data(), values.data(), it.bytes.size());
  items_[name] = std::move(it);
}

void WeightWriter::AddF16(const std::string& name, std::vector<int64_t> dims,
                          std::span<const uint16_t> halves) {
  Item it{weights::DType::kF16, std::move(dims), std::vector<uint8_t>(halves.size() * 2)};
  std::memcpy(it.bytes.data(), halves.data(), it.bytes.size());
  items_[name] = std::move(it);
}

void WeightWriter::AddU8(const std::string& name, std::span<const uint8_t> bytes) {
  items_[name] =
      Item{weights::DType::kU8, {static_cast<int64_t>(bytes.size())}, {bytes.begin(), bytes.end()}};
}

std::string WeightWriter::HeaderJson() const {
  nlohmann::json j = nlohmann::json::object();
  if (!metadata_.empty()) j[std::string(weights::kMetadataKey)] = metadata_;
  uint64_t offset = 0;
  for (const auto& [name, it] : items_) {
    j[name] = {{"dtype", std::string(weights::DTypeName(it.dtype))},
               {"shape", it.dims},
               {"data_offsets", {offset, offset + it.bytes.size()}}};
    offset += (it.bytes.size() + 7) / 8 * 8;
  }
  std::string s = j.dump();
  while ((s.size() + 8) % 8 != 0) s.push_back(' ');
  return s;
}

std::vector<uint8_t> WeightWriter::Serialize() const {
  const std::string header = HeaderJson();
  std::vector<uint8_t> out;
  out.reserve(8 + header.size());
  const uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>(n >> (8 * i)));
  out.insert(out.end(), header.begin(), header.end());
  for (const auto& [name, it] : items_) {
    out.insert(out.end(), it.bytes.begin(), it.bytes.end());
    out.resize((out.size() - 8 - header.size() + 7) / 8 * 8 + 8 + header.size(), 0);
  }
  return out;
}

absl::Status WeightWriter::WriteFile(const std::string& path) const {
  const std::vector<uint8_t> bytes = Serialize();
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return absl::InternalError(absl::StrCat("cannot write '", path, "'"));
  const size_t n = std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
  if (n != bytes.size()) return absl::InternalError(absl::StrCat("short write to '", path, "'"));
  return absl::OkStatus();
}

uint16_t FloatToHalf(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  const uint32_t sign = (x >> 16) & 0x8000u;
  const int32_t exp = static_cast<int32_t>((x >> 23) & 0xff) - 127 + 15;
  uint32_t mant = x & 0x7fffffu;
  if (((x >> 23) & 0xff) == 0xff)
    return static_cast<uint16_t>(sign | 0x7c00u | (mant ? 0x200u : 0));
  if (exp >= 31) return static_cast<uint16_t>(sign | 0x7c00u);
  if (exp <= 0) {
    if (exp < -10) return static_cast<uint16_t>(sign);
    mant |= 0x800000u;
    const int shift = 14 - exp;
    uint32_t h = mant >> shift;
    const uint32_t rem = mant & ((1u << shift) - 1), half = 1u << (shift - 1);
    if (rem > half || (rem == half && (h & 1))) ++h;
    return static_cast<uint16_t>(sign | h);
  }
  uint32_t h = (static_cast<uint32_t>(exp) << 10) | (mant >> 13);
  const uint32_t rem = mant & 0x1fffu;
  if (rem > 0x1000u || (rem == 0x1000u && (h & 1))) ++h;
  return static_cast<uint16_t>(sign | h);
}

}  // namespace potamoi::engine
