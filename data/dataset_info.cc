// dataset.json: DatasetInfo <-> text (part of dataset_io.h).
#include <limits>

#include "data/dataset_io.h"
#include "data/internal/json_fields.h"
#include "data/internal/status_macros.h"
#include "data/internal/text.h"

namespace potamoi::data {

using internal::Json;

std::string SerializeDatasetInfo(const DatasetInfo& info) {
  Json j = Json::object();
  j["format"] = info.format;
  j["generator"] = info.generator;
  j["seed"] = info.seed;
  j["image_width"] = info.image_width;
  j["image_height"] = info.image_height;
  j["num_samples"] = info.num_samples;
  // Replace rather than throw on invalid UTF-8 in the generator string.
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

absl::StatusOr<DatasetInfo> ParseDatasetInfo(std::string_view text) {
  Json j;
  try {
    j = Json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(internal::Cat("dataset.json: ", e.what()));
  }
  if (!j.is_object()) return absl::InvalidArgumentError("dataset.json: expected an object");
  DatasetInfo info;
  POTAMOI_DATA_ASSIGN_OR_RETURN(const Json* format, internal::RequireField(j, "", "format"));
  POTAMOI_DATA_ASSIGN_OR_RETURN(info.format, internal::AsString(*format, "format"));
  if (info.format != kDatasetFormat) {
    return absl::InvalidArgumentError(internal::Cat("dataset.json: format: expected '",
                                                    kDatasetFormat, "', got '", info.format, "'"));
  }
  if (const Json* v = internal::FindField(j, "generator")) {
    POTAMOI_DATA_ASSIGN_OR_RETURN(info.generator, internal::AsString(*v, "generator"));
  }
  if (const Json* v = internal::FindField(j, "seed")) {
    if (!v->is_number_unsigned()) {
      return absl::InvalidArgumentError("dataset.json: seed: expected a non-negative integer");
    }
    info.seed = v->get<uint64_t>();
  }
  const std::pair<std::string_view, int*> ints[] = {{"image_width", &info.image_width},
                                                    {"image_height", &info.image_height},
                                                    {"num_samples", &info.num_samples}};
  for (const auto& [key, out] : ints) {
    const Json* v = internal::FindField(j, key);
    if (v == nullptr) continue;
    POTAMOI_DATA_ASSIGN_OR_RETURN(int64_t n, internal::AsInt(*v, key));
    if (n < 0 || n > std::numeric_limits<int>::max()) {
      return absl::InvalidArgumentError(
          internal::Cat("dataset.json: ", key, ": expected a non-negative int, got ", n));
    }
    *out = static_cast<int>(n);
  }
  return info;
}

}  // namespace potamoi::data
