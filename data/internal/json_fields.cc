#include "data/internal/json_fields.h"

#include <cmath>
#include <limits>

#include "data/internal/number_text.h"

namespace potamoi::data::internal {
namespace {

std::string_view TypeName(const Json& v) { return v.type_name(); }

}  // namespace

std::string FieldPath(std::string_view parent, std::string_view key) {
  return parent.empty() ? std::string(key) : internal::Cat(parent, ".", key);
}

absl::Status FieldError(std::string_view path, std::string_view message) {
  return absl::InvalidArgumentError(internal::Cat(path, ": ", message));
}

absl::StatusOr<const Json*> RequireField(const Json& obj, std::string_view parent,
                                         std::string_view key) {
  const Json* v = FindField(obj, key);
  if (v == nullptr) return FieldError(FieldPath(parent, key), "missing");
  return v;
}

const Json* FindField(const Json& obj, std::string_view key) {
  if (!obj.is_object()) return nullptr;
  const auto it = obj.find(std::string(key));
  return it == obj.end() ? nullptr : &*it;
}

absl::StatusOr<std::string> AsString(const Json& v, std::string_view path) {
  if (!v.is_string()) {
    return FieldError(path, internal::Cat("expected a string, got ", TypeName(v)));
  }
  return v.get<std::string>();
}

absl::StatusOr<int64_t> AsInt(const Json& v, std::string_view path) {
  if (v.is_number_unsigned()) {
    const uint64_t u = v.get<uint64_t>();
    if (u > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      return FieldError(path, "integer out of range");
    }
    return static_cast<int64_t>(u);
  }
  if (v.is_number_integer()) return v.get<int64_t>();
  return FieldError(path, internal::Cat("expected an integer, got ", TypeName(v)));
}

absl::StatusOr<float> AsFloat(const Json& v, std::string_view path) {
  if (!v.is_number()) {
    return FieldError(path, internal::Cat("expected a number, got ", TypeName(v)));
  }
  const double d = v.get<double>();
  const float f = static_cast<float>(d);
  if (!std::isfinite(f)) return FieldError(path, "number out of float range");
  return f;
}

absl::StatusOr<bool> AsBool(const Json& v, std::string_view path) {
  if (!v.is_boolean()) {
    return FieldError(path, internal::Cat("expected true or false, got ", TypeName(v)));
  }
  return v.get<bool>();
}

absl::StatusOr<BoxXyxy> AsBox(const Json& v, std::string_view path) {
  if (!v.is_array() || v.size() != 4) {
    return FieldError(path, internal::Cat("expected [x1, y1, x2, y2] (4 numbers), got ",
                                          v.is_array() ? internal::Cat(v.size(), " elements")
                                                       : std::string(TypeName(v))));
  }
  BoxXyxy box;
  for (size_t i = 0; i < 4; ++i) {
    absl::StatusOr<float> f = AsFloat(v[i], internal::Cat(path, "[", i, "]"));
    if (!f.ok()) return f.status();
    box[i] = *f;
  }
  return box;
}

Json FloatJson(float v) { return Json(FloatAsShortDouble(v)); }

Json BoxJson(const BoxXyxy& box) {
  Json out = Json::array();
  for (float f : box) out.push_back(FloatJson(f));
  return out;
}

}  // namespace potamoi::data::internal
