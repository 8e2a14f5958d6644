#include "engine/weights/reader.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "data/file_io.h"
#include "engine/base/json_excerpt.h"
#include "engine/base/status_macros.h"
#include "nlohmann/json.hpp"

namespace potamoi::engine {
namespace {

using nlohmann::json;
using weights::DType;

absl::StatusOr<DType> ParseDType(const std::string& s) {
  if (s == "F32") return DType::kF32;
  if (s == "F16") return DType::kF16;
  if (s == "BF16") return DType::kBF16;
  if (s == "U8") return DType::kU8;
  return absl::DataLossError(
      absl::StrCat("unsupported dtype '", s, "' (expected F32, F16, BF16 or U8)"));
}

std::string DimsString(const std::vector<int64_t>& d) { return "[" + absl::StrJoin(d, ", ") + "]"; }

}  // namespace

WeightFile::~WeightFile() = default;

absl::StatusOr<std::unique_ptr<WeightFile>> WeightFile::Open(const std::string& path) {
  auto wf = std::unique_ptr<WeightFile>(new WeightFile());
  // Read, not memory-mapped: a mapping ties the engine to the file, so a model file
  // overwritten in place (`cp new.safetensors model.safetensors`) would change the weights
  // under a serving daemon or, truncated first, kill it with SIGBUS.
  POTAMOI_ASSIGN_OR_RETURN(wf->owned_bytes_, data::ReadFile(path));
  POTAMOI_RETURN_IF_ERROR(wf->Parse(path));
  return wf;
}

absl::StatusOr<std::unique_ptr<WeightFile>> WeightFile::FromBytes(std::span<const uint8_t> bytes,
                                                                  const std::string& label) {
  auto wf = std::unique_ptr<WeightFile>(new WeightFile());
  wf->owned_bytes_.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  POTAMOI_RETURN_IF_ERROR(wf->Parse(label));
  return wf;
}

absl::Status WeightFile::Parse(const std::string& label) {
  const std::span<const uint8_t> file(reinterpret_cast<const uint8_t*>(owned_bytes_.data()),
                                      owned_bytes_.size());
  auto loss = [&](auto&&... parts) {
    return absl::DataLossError(absl::StrCat(label, ": ", parts...));
  };
  if (file.size() < 8)
    return loss("file too short for a safetensors header: ", file.size(), " bytes, expected >= 8");
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | file[i];
  if (n > weights::kMaxHeaderBytes)
    return loss("header size ", n, " exceeds the limit of ", weights::kMaxHeaderBytes);
  if (n > file.size() - 8)
    return loss("truncated header: header size ", n, " but only ", file.size() - 8,
                " bytes follow");
  const char* hdr = reinterpret_cast<const char*>(file.data() + 8);
  json j = json::parse(hdr, hdr + n, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return loss("header is not valid JSON");
  if (!j.is_object()) return loss("header is not a JSON object");
  blob_ = file.subspan(8 + n);

  std::vector<std::pair<uint64_t, uint64_t>> ranges;
  std::vector<const std::string*> range_names;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& name = it.key();
    const json& v = it.value();
    if (name == weights::kMetadataKey) {
      if (!v.is_object()) return loss("__metadata__ is not an object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string())
          return loss("__metadata__ '", m.key(), "': expected a string, got ",
                      JsonExcerpt(m.value()));
        metadata_[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    auto bad = [&](auto&&... parts) { return loss("tensor '", name, "': ", parts...); };
    if (!v.is_object()) return bad("entry is not an object");
    auto dt = v.find("dtype"), sh = v.find("shape"), off = v.find("data_offsets");
    if (dt == v.end() || sh == v.end() || off == v.end())
      return bad("entry needs dtype, shape and data_offsets");
    if (!dt->is_string()) return bad("dtype is not a string");
    Entry e;
    auto dtype = ParseDType(dt->get<std::string>());
    if (!dtype.ok()) return bad(dtype.status().message());
    e.dtype = *dtype;
    if (!sh->is_array()) return bad("shape is not a list");
    // Before the loop: a header of one huge shape list must not fill dims first.
    if (sh->size() > static_cast<size_t>(Shape::kMaxRank))
      return bad("rank ", sh->size(), " > ", Shape::kMaxRank);
    uint64_t numel = 1;
    for (const auto& d : *sh) {
      if (!d.is_number_unsigned() && !(d.is_number_integer() && d.get<int64_t>() >= 0))
        return bad("shape entries must be non-negative integers, got ", JsonExcerpt(*sh));
      const uint64_t dim = d.get<uint64_t>();
      if (dim > (uint64_t{1} << 40) || (dim > 0 && numel > (uint64_t{1} << 40) / dim))
        return bad("shape too large: ", JsonExcerpt(*sh));
      numel *= dim;
      e.dims.push_back(static_cast<int64_t>(dim));
    }
    if (!off->is_array() || off->size() != 2 || !(*off)[0].is_number_unsigned() ||
        !(*off)[1].is_number_unsigned())
      return bad("data_offsets must be [begin, end] with non-negative integers, got ",
                 JsonExcerpt(*off));
    e.begin = (*off)[0].get<uint64_t>();
    e.end = (*off)[1].get<uint64_t>();
    if (e.begin > e.end) return bad("data_offsets begin ", e.begin, " > end ", e.end);
    if (e.end > blob_.size())
      return bad("data_offsets [", e.begin, ", ", e.end, ") out of range: data blob has ",
                 blob_.size(), " bytes");
    const uint64_t want = numel * weights::DTypeSize(e.dtype);
    if (e.end - e.begin != want)
      return bad("byte size mismatch: shape ", DimsString(e.dims), " of ",
                 weights::DTypeName(e.dtype), " needs ", want, " bytes, data_offsets give ",
                 e.end - e.begin);
    entries_.emplace(name, std::move(e));
  }
  // Overlaps: sort the non-empty ranges and compare neighbours.
  std::vector<std::pair<const std::string*, const Entry*>> sorted;
  for (const auto& [name, e] : entries_)
    if (e.end > e.begin) sorted.emplace_back(&name, &e);
  std::sort(sorted.begin(), sorted.end(),
            [](auto& a, auto& b) { return a.second->begin < b.second->begin; });
  for (size_t i = 1; i < sorted.size(); ++i)
    if (sorted[i].second->begin < sorted[i - 1].second->end)
      return loss("tensors '", *sorted[i - 1].first, "' [", sorted[i - 1].second->begin, ", ",
                  sorted[i - 1].second->end, ") and '", *sorted[i].first, "' [",
                  sorted[i].second->begin, ", ", sorted[i].second->end, ") overlap");

  auto fmt = metadata_.find(std::string(weights::kMetaFormat));
  if (fmt == metadata_.end())
    return loss("__metadata__ has no 'format' (expected '", weights::kFormat, "')");
  if (fmt->second != weights::kFormat)
    return loss("__metadata__ format: expected '", weights::kFormat, "', got '", fmt->second, "'");

  // F32 views; convert F16/BF16 and unaligned F32.
  for (auto& [name, e] : entries_) {
    if (e.dtype == DType::kU8) continue;
    const uint8_t* src = blob_.data() + e.begin;
    const size_t count = (e.end - e.begin) / weights::DTypeSize(e.dtype);
    if (e.dtype == DType::kF32 && reinterpret_cast<uintptr_t>(src) % alignof(float) == 0) {
      e.f32 = {reinterpret_cast<const float*>(src), count};
      continue;
    }
    std::vector<float> out(count);
    for (size_t i = 0; i < count; ++i) {
      if (e.dtype == DType::kF32) {
        std::memcpy(&out[i], src + 4 * i, 4);
      } else {
        uint16_t h;
        std::memcpy(&h, src + 2 * i, 2);
        out[i] = e.dtype == DType::kF16 ? weights::HalfToFloat(h) : weights::BFloat16ToFloat(h);
      }
    }
    converted_.push_back(std::move(out));
    e.f32 = converted_.back();
  }
  return absl::OkStatus();
}

absl::StatusOr<WeightTensor> WeightFile::FloatAnyShape(const std::string& name) const {
  auto it = entries_.find(name);
  if (it == entries_.end())
    return absl::InvalidArgumentError(
        absl::StrCat("tensor '", name, "': missing from the model file"));
  const Entry& e = it->second;
  if (e.dtype == DType::kU8)
    return absl::InvalidArgumentError(
        absl::StrCat("tensor '", name, "': expected a float dtype, got U8"));
  // A NaN or inf weight loads silently and then turns every answer into nothing.
  const auto bad =
      std::find_if(e.f32.begin(), e.f32.end(), [](float v) { return !std::isfinite(v); });
  if (bad != e.f32.end())
    return absl::InvalidArgumentError(absl::StrCat(
        "tensor '", name, "': value ", bad - e.f32.begin(), " is ", *bad, ", not a finite number"));
  used_.insert(name);
  return WeightTensor{it->first, Shape::FromRange(e.dims.begin(), e.dims.end()), e.f32};
}

absl::StatusOr<WeightTensor> WeightFile::Float(const std::string& name,
                                               const Shape& expected) const {
  POTAMOI_ASSIGN_OR_RETURN(WeightTensor t, FloatAnyShape(name));
  const Entry& e = entries_.at(name);
  const bool same = static_cast<int>(e.dims.size()) == expected.rank() && t.shape == expected;
  if (!same)
    return absl::InvalidArgumentError(absl::StrCat(
        "tensor '", name, "': expected ", expected.ToString(), ", got ", DimsString(e.dims)));
  return t;
}

absl::StatusOr<std::span<const uint8_t>> WeightFile::Bytes(const std::string& name) const {
  auto it = entries_.find(name);
  if (it == entries_.end())
    return absl::InvalidArgumentError(
        absl::StrCat("tensor '", name, "': missing from the model file"));
  if (it->second.dtype != DType::kU8)
    return absl::InvalidArgumentError(absl::StrCat("tensor '", name, "': expected U8, got ",
                                                   weights::DTypeName(it->second.dtype)));
  used_.insert(name);
  return blob_.subspan(it->second.begin, it->second.end - it->second.begin);
}

absl::Status WeightFile::CheckAllUsed() const {
  std::vector<std::string> unused;
  for (const auto& [name, e] : entries_)
    if (!used_.count(name)) unused.push_back("'" + name + "'");
  if (unused.empty()) return absl::OkStatus();
  const size_t total = unused.size();
  if (unused.size() > 10) unused.resize(10);
  return absl::InvalidArgumentError(
      absl::StrCat(total, " tensor(s) in the model file are not used by its config: ",
                   absl::StrJoin(unused, ", "), total > 10 ? ", ..." : ""));
}

}  // namespace potamoi::engine
