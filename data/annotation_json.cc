#include "data/annotation_json.h"

#include <limits>
#include <utility>

#include "data/internal/json_fields.h"
#include "data/internal/status_macros.h"
#include "data/internal/text.h"

namespace potamoi::data {
namespace {

using internal::AsBool;
using internal::AsBox;
using internal::AsEnum;
using internal::AsFloat;
using internal::AsInt;
using internal::AsString;
using internal::FieldError;
using internal::FieldPath;
using internal::FindField;
using internal::FloatJson;
using internal::Json;
using internal::RequireField;

// Reads obj[key] with `convert` into *out when present; leaves *out alone when absent.
template <typename T, typename Convert>
absl::Status ReadOptional(const Json& obj, std::string_view parent, std::string_view key,
                          Convert convert, T* out) {
  const Json* v = FindField(obj, key);
  if (v == nullptr) return absl::OkStatus();
  POTAMOI_DATA_ASSIGN_OR_RETURN(auto value, convert(*v, FieldPath(parent, key)));
  *out = static_cast<T>(value);
  return absl::OkStatus();
}

template <typename T, typename Convert>
absl::Status ReadRequired(const Json& obj, std::string_view parent, std::string_view key,
                          Convert convert, T* out) {
  POTAMOI_DATA_ASSIGN_OR_RETURN(const Json* v, RequireField(obj, parent, key));
  POTAMOI_DATA_ASSIGN_OR_RETURN(auto value, convert(*v, FieldPath(parent, key)));
  *out = static_cast<T>(value);
  return absl::OkStatus();
}

// An int field that must fit int (never wrapped); `lowest` is the smallest value allowed.
absl::StatusOr<int> AsIntFrom(const Json& v, std::string_view path, int lowest,
                              std::string_view expected) {
  POTAMOI_DATA_ASSIGN_OR_RETURN(int64_t n, AsInt(v, path));
  if (n < lowest || n > std::numeric_limits<int>::max()) {
    return FieldError(path, internal::Cat("expected ", expected, ", got ", n));
  }
  return static_cast<int>(n);
}

absl::StatusOr<int> AsDimension(const Json& v, std::string_view path) {
  return AsIntFrom(v, path, 0, "a non-negative int");
}

// "instance", "count".
absl::StatusOr<int> AsInt32(const Json& v, std::string_view path) {
  return AsIntFrom(v, path, std::numeric_limits<int>::min(), "a 32-bit int");
}

// [height, width].
absl::StatusOr<std::pair<int, int>> AsSize(const Json& v, std::string_view path) {
  if (!v.is_array() || v.size() != 2) {
    return FieldError(path, "expected [height, width]");
  }
  POTAMOI_DATA_ASSIGN_OR_RETURN(int h, AsDimension(v[0], internal::Cat(path, "[0]")));
  POTAMOI_DATA_ASSIGN_OR_RETURN(int w, AsDimension(v[1], internal::Cat(path, "[1]")));
  return std::make_pair(h, w);
}

absl::StatusOr<std::vector<uint32_t>> AsCounts(const Json& v, std::string_view path) {
  if (v.is_string()) {
    absl::StatusOr<std::vector<uint32_t>> counts = DecompressCounts(v.get<std::string>());
    if (!counts.ok()) return FieldError(path, internal::Piece(counts.status().message()));
    return counts;
  }
  if (!v.is_array()) {
    return FieldError(
        path, internal::Cat("expected a string or a list of run lengths, got ", v.type_name()));
  }
  std::vector<uint32_t> counts;
  counts.reserve(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    const std::string item = internal::Cat(path, "[", i, "]");
    POTAMOI_DATA_ASSIGN_OR_RETURN(int64_t n, AsInt(v[i], item));
    if (n < 0 || n > std::numeric_limits<uint32_t>::max()) {
      return FieldError(item, internal::Cat("run length ", n, " outside [0, 2^32)"));
    }
    counts.push_back(static_cast<uint32_t>(n));
  }
  return counts;
}

absl::StatusOr<Target> ReadTarget(const Json& v, const std::string& path) {
  if (!v.is_object()) return FieldError(path, "expected an object");
  Target t;
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, path, "instance", AsInt32, &t.instance));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, path, "category", AsEnum<Category>, &t.category));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, path, "box", AsBox, &t.box));
  POTAMOI_DATA_ASSIGN_OR_RETURN(const Json* mask, RequireField(v, path, "mask"));
  POTAMOI_DATA_ASSIGN_OR_RETURN(t.mask, RleFromJson(*mask, FieldPath(path, "mask")));
  return t;
}

absl::StatusOr<SceneObject> ReadObject(const Json& v, const std::string& path) {
  if (!v.is_object()) return FieldError(path, "expected an object");
  SceneObject o;
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, path, "instance", AsInt32, &o.instance));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, path, "category", AsEnum<Category>, &o.category));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadOptional(v, path, "color", AsString, &o.color));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadOptional(v, path, "size", AsEnum<SizeClass>, &o.size));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadOptional(v, path, "distance_m", AsFloat, &o.distance_m));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadOptional(v, path, "bearing_deg", AsFloat, &o.bearing_deg));
  POTAMOI_DATA_RETURN_IF_ERROR(
      ReadOptional(v, path, "radial_velocity_mps", AsFloat, &o.radial_velocity_mps));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadOptional(v, path, "speed_mps", AsFloat, &o.speed_mps));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadOptional(v, path, "motion", AsEnum<Motion>, &o.motion));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadOptional(v, path, "box", AsBox, &o.box));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadOptional(v, path, "visible", AsBool, &o.visible));
  POTAMOI_DATA_RETURN_IF_ERROR(
      ReadOptional(v, path, "image_region", AsEnum<ImageRegion>, &o.image_region));
  return o;
}

// Reads an optional filter into a std::optional member.
template <typename T, typename Convert>
absl::Status ReadFilter(const Json& obj, std::string_view key, Convert convert,
                        std::optional<T>* out) {
  const Json* v = FindField(obj, key);
  if (v == nullptr || v->is_null()) return absl::OkStatus();
  POTAMOI_DATA_ASSIGN_OR_RETURN(auto value, convert(*v, FieldPath("query", key)));
  *out = static_cast<T>(value);
  return absl::OkStatus();
}

absl::StatusOr<Query> ReadQuery(const Json& v) {
  if (!v.is_object()) return FieldError("query", "expected an object");
  Query q;
  POTAMOI_DATA_RETURN_IF_ERROR(ReadFilter(v, "category", AsEnum<Category>, &q.category));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadFilter(v, "color", AsString, &q.color));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadFilter(v, "size", AsEnum<SizeClass>, &q.size));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadFilter(v, "image_region", AsEnum<ImageRegion>, &q.image_region));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadFilter(v, "motion", AsEnum<Motion>, &q.motion));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadFilter(v, "max_distance_m", AsFloat, &q.max_distance_m));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadFilter(v, "min_distance_m", AsFloat, &q.min_distance_m));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadFilter(v, "min_speed_mps", AsFloat, &q.min_speed_mps));
  POTAMOI_DATA_RETURN_IF_ERROR(
      ReadOptional(v, "query", "superlative", AsEnum<Superlative>, &q.superlative));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadOptional(v, "query", "count", AsInt32, &q.count));
  if (q.count < 0) return FieldError("query.count", "must be >= 0");
  return q;
}

absl::Status ReadArray(const Json& obj, std::string_view key, bool required, const Json** out) {
  *out = FindField(obj, key);
  if (*out == nullptr) {
    return required ? FieldError(key, "missing") : absl::OkStatus();
  }
  if (!(*out)->is_array()) {
    return FieldError(key, internal::Cat("expected a list, got ", (*out)->type_name()));
  }
  return absl::OkStatus();
}

absl::StatusOr<Annotation> ReadAnnotation(const Json& v) {
  if (!v.is_object()) return FieldError("annotation", "expected a JSON object");
  Annotation a;
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, "", "id", AsString, &a.id));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, "", "frame", AsString, &a.frame));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, "", "split", AsEnum<Split>, &a.split));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, "", "prompt", AsString, &a.prompt));
  POTAMOI_DATA_RETURN_IF_ERROR(
      ReadRequired(v, "", "sentence_pattern", AsEnum<SentencePattern>, &a.sentence_pattern));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, "", "query_type", AsEnum<QueryType>, &a.query_type));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, "", "waterway", AsEnum<Waterway>, &a.waterway));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadRequired(v, "", "lighting", AsEnum<Lighting>, &a.lighting));
  POTAMOI_DATA_ASSIGN_OR_RETURN(const Json* size, RequireField(v, "", "image_size"));
  POTAMOI_DATA_ASSIGN_OR_RETURN(auto hw, AsSize(*size, "image_size"));
  a.image_height = hw.first;
  a.image_width = hw.second;
  const Json* list = nullptr;
  POTAMOI_DATA_RETURN_IF_ERROR(ReadArray(v, "targets", /*required=*/true, &list));
  for (size_t i = 0; i < list->size(); ++i) {
    POTAMOI_DATA_ASSIGN_OR_RETURN(Target t,
                                  ReadTarget((*list)[i], internal::Cat("targets[", i, "]")));
    a.targets.push_back(std::move(t));
  }
  POTAMOI_DATA_ASSIGN_OR_RETURN(const Json* mask, RequireField(v, "", "mask"));
  POTAMOI_DATA_ASSIGN_OR_RETURN(a.mask, RleFromJson(*mask, "mask"));
  POTAMOI_DATA_RETURN_IF_ERROR(ReadArray(v, "objects", /*required=*/false, &list));
  for (size_t i = 0; list != nullptr && i < list->size(); ++i) {
    POTAMOI_DATA_ASSIGN_OR_RETURN(SceneObject o,
                                  ReadObject((*list)[i], internal::Cat("objects[", i, "]")));
    a.objects.push_back(std::move(o));
  }
  if (const Json* q = FindField(v, "query"); q != nullptr && !q->is_null()) {
    POTAMOI_DATA_ASSIGN_OR_RETURN(a.query, ReadQuery(*q));
  }
  POTAMOI_DATA_RETURN_IF_ERROR(ValidateAnnotation(a));
  return a;
}

absl::Status CheckMask(const RleMask& m, const Annotation& a, std::string_view path) {
  if (m.height != a.image_height || m.width != a.image_width) {
    return FieldError(internal::Cat(path, ".size"),
                      internal::Cat("expected [", a.image_height, ", ", a.image_width,
                                    "] (image_size), got [", m.height, ", ", m.width, "]"));
  }
  if (absl::Status s = Validate(m); !s.ok()) {
    return FieldError(internal::Cat(path, ".counts"), internal::Piece(s.message()));
  }
  return absl::OkStatus();
}

Json QueryToJson(const Query& q) {
  Json j = Json::object();
  if (q.category) j["category"] = Name(*q.category);
  if (q.color) j["color"] = *q.color;
  if (q.size) j["size"] = Name(*q.size);
  if (q.image_region) j["image_region"] = Name(*q.image_region);
  if (q.motion) j["motion"] = Name(*q.motion);
  if (q.max_distance_m) j["max_distance_m"] = FloatJson(*q.max_distance_m);
  if (q.min_distance_m) j["min_distance_m"] = FloatJson(*q.min_distance_m);
  if (q.min_speed_mps) j["min_speed_mps"] = FloatJson(*q.min_speed_mps);
  j["superlative"] = Name(q.superlative);
  j["count"] = q.count;
  return j;
}

Json ObjectToJson(const SceneObject& o) {
  Json j = Json::object();
  j["instance"] = o.instance;
  j["category"] = Name(o.category);
  j["color"] = o.color;
  j["size"] = Name(o.size);
  j["distance_m"] = FloatJson(o.distance_m);
  j["bearing_deg"] = FloatJson(o.bearing_deg);
  j["radial_velocity_mps"] = FloatJson(o.radial_velocity_mps);
  j["speed_mps"] = FloatJson(o.speed_mps);
  j["motion"] = Name(o.motion);
  j["box"] = internal::BoxJson(o.box);
  j["visible"] = o.visible;
  j["image_region"] = Name(o.image_region);
  return j;
}

}  // namespace

bool IsValidId(std::string_view id) {
  // Dots: WaterScenes names frames by their timestamp ("1664246698.44130"). Not first, so
  // no id is "." or ".." or a hidden file, and none leaves its folder.
  if (id.empty() || id.front() == '.') return false;
  for (char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

absl::Status ValidateAnnotation(const Annotation& a) {
  if (!IsValidId(a.id)) return FieldError("id", internal::Cat("invalid id '", a.id, "'"));
  if (!IsValidId(a.frame)) {
    return FieldError("frame", internal::Cat("invalid frame id '", a.frame, "'"));
  }
  if (a.image_height <= 0 || a.image_width <= 0) {
    return FieldError("image_size", internal::Cat("expected positive [height, width], got [",
                                                  a.image_height, ", ", a.image_width, "]"));
  }
  for (size_t i = 0; i < a.targets.size(); ++i) {
    POTAMOI_DATA_RETURN_IF_ERROR(
        CheckMask(a.targets[i].mask, a, internal::Cat("targets[", i, "].mask")));
  }
  POTAMOI_DATA_RETURN_IF_ERROR(CheckMask(a.mask, a, "mask"));
  std::vector<RleMask> masks;
  for (const Target& t : a.targets) masks.push_back(t.mask);
  const RleMask expected = masks.empty() ? EmptyMask(a.image_height, a.image_width) : Union(masks);
  const uint64_t inter = IntersectionArea(expected, a.mask);
  if (inter != expected.Area() || inter != a.mask.Area()) {
    return FieldError("mask",
                      internal::Cat("is not the union of the target masks (area ", a.mask.Area(),
                                    ", union area ", expected.Area(), ", overlap ", inter, ")"));
  }
  if (a.query.has_value() && a.query->count < 0) return FieldError("query.count", "must be >= 0");
  return absl::OkStatus();
}

nlohmann::ordered_json RleToJson(const RleMask& rle) {
  Json j = Json::object();
  j["size"] = Json::array({rle.height, rle.width});
  j["counts"] = CompressCounts(rle.counts);
  return j;
}

absl::StatusOr<RleMask> RleFromJson(const nlohmann::ordered_json& value, std::string_view field) {
  if (!value.is_object()) return FieldError(field, "expected {\"size\": ..., \"counts\": ...}");
  RleMask rle;
  POTAMOI_DATA_ASSIGN_OR_RETURN(const Json* size, RequireField(value, field, "size"));
  POTAMOI_DATA_ASSIGN_OR_RETURN(auto hw, AsSize(*size, FieldPath(field, "size")));
  rle.height = hw.first;
  rle.width = hw.second;
  POTAMOI_DATA_ASSIGN_OR_RETURN(const Json* counts, RequireField(value, field, "counts"));
  POTAMOI_DATA_ASSIGN_OR_RETURN(rle.counts, AsCounts(*counts, FieldPath(field, "counts")));
  if (absl::Status s = Validate(rle); !s.ok()) {
    return FieldError(FieldPath(field, "counts"), internal::Piece(s.message()));
  }
  return rle;
}

nlohmann::ordered_json AnnotationToJson(const Annotation& a) {
  Json j = Json::object();
  j["id"] = a.id;
  j["frame"] = a.frame;
  j["split"] = Name(a.split);
  j["prompt"] = a.prompt;
  j["sentence_pattern"] = Name(a.sentence_pattern);
  j["query_type"] = Name(a.query_type);
  j["waterway"] = Name(a.waterway);
  j["lighting"] = Name(a.lighting);
  j["image_size"] = Json::array({a.image_height, a.image_width});
  Json targets = Json::array();
  for (const Target& t : a.targets) {
    Json jt = Json::object();
    jt["instance"] = t.instance;
    jt["category"] = Name(t.category);
    jt["box"] = internal::BoxJson(t.box);
    jt["mask"] = RleToJson(t.mask);
    targets.push_back(std::move(jt));
  }
  j["targets"] = std::move(targets);
  j["mask"] = RleToJson(a.mask);
  if (!a.objects.empty()) {
    Json objects = Json::array();
    for (const SceneObject& o : a.objects) objects.push_back(ObjectToJson(o));
    j["objects"] = std::move(objects);
  }
  if (a.query.has_value()) j["query"] = QueryToJson(*a.query);
  return j;
}

absl::StatusOr<Annotation> AnnotationFromJson(const nlohmann::ordered_json& value) {
  try {
    return ReadAnnotation(value);
  } catch (const std::exception& e) {  // all type checks precede get<>, so this is a bug
    return absl::InternalError(internal::Cat("annotation JSON: ", e.what()));
  }
}

absl::StatusOr<std::string> SerializeAnnotation(const Annotation& annotation) {
  try {
    return AnnotationToJson(annotation).dump(2) + "\n";
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(
        internal::Cat("annotation '", annotation.id, "': ", e.what()));
  }
}

absl::StatusOr<Annotation> ParseAnnotation(std::string_view text) {
  Json j;
  try {
    j = Json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(internal::Cat("annotation JSON: ", e.what()));
  }
  return AnnotationFromJson(j);
}

}  // namespace potamoi::data
