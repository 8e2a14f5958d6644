// Test-only reader for the reference's fixture files (inputs/outputs.safetensors), which
// hold dtypes the engine's WeightFile rejects (I64, F64) and carry no potamoi metadata.
#pragma once

#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "nlohmann/json.hpp"

namespace potamoi::engine::testing {

struct RawTensor {
  std::string dtype;
  std::vector<int64_t> shape;
  std::string bytes;

  int64_t numel() const {
    int64_t n = 1;
    for (int64_t d : shape) n *= d;
    return n;
  }
  std::vector<float> AsFloat() const {
    std::vector<float> out(numel());
    if (dtype == "F32") {
      std::memcpy(out.data(), bytes.data(), out.size() * 4);
    } else if (dtype == "F64") {
      for (size_t i = 0; i < out.size(); ++i) {
        double d;
        std::memcpy(&d, bytes.data() + 8 * i, 8);
        out[i] = static_cast<float>(d);
      }
    }
    return out;
  }
  std::vector<int64_t> AsInt() const {
    std::vector<int64_t> out(numel());
    for (size_t i = 0; i < out.size(); ++i) {
      if (dtype == "I64") {
        std::memcpy(&out[i], bytes.data() + 8 * i, 8);
      } else if (dtype == "I32") {
        int32_t v;
        std::memcpy(&v, bytes.data() + 4 * i, 4);
        out[i] = v;
      } else if (dtype == "U8" || dtype == "BOOL") {
        out[i] = static_cast<uint8_t>(bytes[i]);
      } else if (dtype == "F32") {
        float v;
        std::memcpy(&v, bytes.data() + 4 * i, 4);
        out[i] = static_cast<int64_t>(v);
      }
    }
    return out;
  }
};

// Empty map on any error.
inline std::map<std::string, RawTensor> ReadSafetensors(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string data = ss.str();
  std::map<std::string, RawTensor> out;
  if (data.size() < 8) return out;
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<uint8_t>(data[i]);
  if (8 + n > data.size()) return out;
  auto j = nlohmann::json::parse(data.substr(8, n), nullptr, false);
  if (!j.is_object()) return out;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "__metadata__") continue;
    RawTensor t;
    t.dtype = it.value()["dtype"].get<std::string>();
    t.shape = it.value()["shape"].get<std::vector<int64_t>>();
    const uint64_t b = it.value()["data_offsets"][0], e = it.value()["data_offsets"][1];
    t.bytes = data.substr(8 + n + b, e - b);
    out[it.key()] = std::move(t);
  }
  return out;
}

}  // namespace potamoi::engine::testing
