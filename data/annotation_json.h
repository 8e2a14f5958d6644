// Annotation <-> JSON (annotations/<id>.json), see docs/dataset.md for the fields.
//
// Writing is deterministic: keys in the documented order (nlohmann::ordered_json), masks as
// pycocotools compressed strings, floats as the shortest decimal that reads back to the same
// float. `objects` is written only when non-empty and `query` only when set. The query is a
// flat object: the set filters among category, color, size, image_region, motion,
// max_distance_m, min_distance_m, min_speed_mps, then superlative and count.
//
// Reading accepts masks with `counts` as a compressed string or as a list of run lengths,
// and checks: required fields and their types, enum names, ids ([A-Za-z0-9_.-]+, no leading dot),
// box arity, RLE sums (Validate), that every mask's size equals image_size and that `mask` is the
// union of the target masks (EmptyMask(h, w) when there are no targets). Errors are
// InvalidArgument naming the field path, e.g. "targets[1].mask.counts: ...".
//
// All functions are thread-safe (no shared state).
#pragma once

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "data/sample.h"
#include "nlohmann/json.hpp"

namespace potamoi::data {

// True when `id` is a valid sample or frame id: non-empty, only [A-Za-z0-9_.-], not
// starting with '.' (WaterScenes frames are timestamps, "1664246698.44130").
bool IsValidId(std::string_view id);
// IsValidId's rule, for messages.
inline constexpr char kIdRule[] = "[A-Za-z0-9_.-]+, not starting with '.'";

// Checks the invariants listed above on an in-memory annotation; InvalidArgument naming the
// field otherwise. AnnotationFromJson and DatasetWriter::WriteSample call it.
absl::Status ValidateAnnotation(const Annotation& annotation);

// {"size": [height, width], "counts": "<compressed>"}.
nlohmann::ordered_json RleToJson(const RleMask& rle);
// Accepts string or list counts; `field` names the value in error messages.
absl::StatusOr<RleMask> RleFromJson(const nlohmann::ordered_json& value,
                                    std::string_view field = "mask");

// Does not validate; see ValidateAnnotation.
nlohmann::ordered_json AnnotationToJson(const Annotation& annotation);
absl::StatusOr<Annotation> AnnotationFromJson(const nlohmann::ordered_json& value);

// Text form: AnnotationToJson dumped with 2-space indent and a trailing newline.
// InvalidArgument when a string is not valid UTF-8.
absl::StatusOr<std::string> SerializeAnnotation(const Annotation& annotation);
// InvalidArgument on a JSON syntax error (with nlohmann's position) or a field error.
absl::StatusOr<Annotation> ParseAnnotation(std::string_view text);

}  // namespace potamoi::data
