// Typed, path-aware field access on nlohmann::ordered_json objects, so every reader error
// names the field ("targets[2].box: expected 4 numbers, got 3"). None of these throw.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "data/internal/text.h"
#include "data/sample.h"
#include "nlohmann/json.hpp"

namespace potamoi::data::internal {

using Json = nlohmann::ordered_json;

// "parent.key", or "key" when parent is empty.
std::string FieldPath(std::string_view parent, std::string_view key);
absl::Status FieldError(std::string_view path, std::string_view message);

// The member `key` of `obj`; InvalidArgument "<path>: missing" when absent. nullptr result
// from FindField means absent (for optional fields).
absl::StatusOr<const Json*> RequireField(const Json& obj, std::string_view parent,
                                         std::string_view key);
const Json* FindField(const Json& obj, std::string_view key);

// Conversions of one value; `path` names it in errors.
absl::StatusOr<std::string> AsString(const Json& v, std::string_view path);
absl::StatusOr<int64_t> AsInt(const Json& v, std::string_view path);
absl::StatusOr<float> AsFloat(const Json& v, std::string_view path);
absl::StatusOr<bool> AsBool(const Json& v, std::string_view path);
absl::StatusOr<BoxXyxy> AsBox(const Json& v, std::string_view path);

template <typename Enum>
absl::StatusOr<Enum> AsEnum(const Json& v, std::string_view path) {
  absl::StatusOr<std::string> s = AsString(v, path);
  if (!s.ok()) return s.status();
  const std::optional<Enum> e = Parse<Enum>(*s);
  if (!e.has_value()) return FieldError(path, internal::Cat("unknown value '", *s, "'"));
  return *e;
}

// A float as JSON: the shortest decimal that reads back to the same float.
Json FloatJson(float v);
Json BoxJson(const BoxXyxy& box);

}  // namespace potamoi::data::internal
