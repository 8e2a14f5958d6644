// Test-only: writes a copy of a model file with edited metadata or tensors (a changed
// config key, a missing or reshaped tensor, F16 storage), for loading tests.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "engine/weights/reader.h"
#include "engine/weights/writer.h"
#include "nlohmann/json.hpp"

namespace potamoi::engine::testing {

struct RewriteOptions {
  bool to_f16 = false;                           // store float tensors as F16
  bool copy_tensors = true;                      // false: only the metadata is copied
  std::function<bool(const std::string&)> keep;  // tensors to copy (all when empty)
};

// Copies `src` to `dst`: metadata, then tensors as `options` says, then `edit` on the
// writer (which may overwrite either).
inline absl::Status RewriteModel(const std::string& src, const std::string& dst,
                                 const std::function<void(WeightWriter&, const WeightFile&)>& edit,
                                 const RewriteOptions& options = {}) {
  auto file = WeightFile::Open(src);
  if (!file.ok()) return file.status();
  WeightWriter w;
  for (const auto& [k, v] : (*file)->metadata()) w.SetMetadata(k, v);
  for (const auto& [name, e] : (*file)->entries()) {
    if (!options.copy_tensors || (options.keep && !options.keep(name))) continue;
    if (e.dtype == weights::DType::kU8) {
      auto bytes = (*file)->Bytes(name);
      if (!bytes.ok()) return bytes.status();
      w.AddU8(name, *bytes);
    } else if (options.to_f16) {
      std::vector<uint16_t> halves(e.f32.size());
      for (size_t i = 0; i < halves.size(); ++i) halves[i] = FloatToHalf(e.f32[i]);
      w.AddF16(name, e.dims, halves);
    } else {
      w.AddF32(name, e.dims, e.f32);
    }
  }
  edit(w, **file);
  return w.WriteFile(dst);
}

// Copies `src` to `dst` with `edit` applied to its config (the "config" metadata JSON).
inline absl::Status RewriteConfig(const std::string& src, const std::string& dst,
                                  const std::function<void(nlohmann::json&)>& edit) {
  return RewriteModel(src, dst, [&](WeightWriter& w, const WeightFile& file) {
    auto config = nlohmann::json::parse(file.metadata().at("config"));
    edit(config);
    w.SetMetadata("config", config.dump());
  });
}

}  // namespace potamoi::engine::testing
