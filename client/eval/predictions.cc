#include "client/eval/predictions.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <string_view>
#include <utility>

#include "absl/strings/str_cat.h"
#include "client/internal/status_macros.h"
#include "data/annotation_json.h"
#include "data/file_io.h"
#include "nlohmann/json.hpp"

namespace potamoi::client::eval {
namespace {

using Json = nlohmann::ordered_json;

absl::Status FieldError(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
}

absl::StatusOr<PredictedTarget> ParseTarget(const Json& t, const std::string& field) {
  if (!t.is_object()) return FieldError(field, "expected an object");
  PredictedTarget out;
  auto box = t.find("box");
  if (box == t.end() || !box->is_array() || box->size() != 4) {
    return FieldError(field + ".box", "expected [x1, y1, x2, y2]");
  }
  for (int i = 0; i < 4; ++i) {
    if (!(*box)[i].is_number()) return FieldError(field + ".box", "expected numbers");
    out.detection.box[i] = (*box)[i].get<double>();
  }
  // A box with a negative side is no box: COCO's evaluator would ignore it unmatched (its
  // area is outside every area range) where a false positive is counted here.
  const auto& b = out.detection.box;
  if (!(std::isfinite(b[0]) && std::isfinite(b[1]) && std::isfinite(b[2]) && std::isfinite(b[3]) &&
        b[2] >= b[0] && b[3] >= b[1])) {
    return FieldError(field + ".box", "expected finite x1 <= x2 and y1 <= y2");
  }
  auto score = t.find("score");
  if (score == t.end() || !score->is_number()) {
    return FieldError(field + ".score", "expected a number");
  }
  out.detection.score = score->get<double>();
  // The radar fields are optional, but one that is present must be what it says: a
  // mistyped range scored as 0 m, or a count written as 3.0 dropping the target's range,
  // would skew the radar accuracy without a word.
  for (auto [key, value] : {std::pair{"range_m", &out.range_m},
                            std::pair{"radial_velocity_mps", &out.radial_velocity_mps}}) {
    auto it = t.find(key);
    if (it == t.end() || it->is_null()) continue;
    if (!it->is_number()) return FieldError(absl::StrCat(field, ".", key), "expected a number");
    *value = it->get<double>();
  }
  if (auto it = t.find("radar_point_count"); it != t.end() && !it->is_null()) {
    // JSON writers in other languages may write an integral count as 3.0.
    const double count = it->is_number() ? it->get<double>() : -1;
    if (!(count >= 0 && count <= std::numeric_limits<int>::max() && std::floor(count) == count)) {
      return FieldError(field + ".radar_point_count", "expected a non-negative integer");
    }
    out.radar_point_count = static_cast<int>(count);
  }
  return out;
}

}  // namespace

std::string FormatPrediction(const Prediction& p) {
  Json j;
  j["id"] = p.id;
  Json targets = Json::array();
  for (const PredictedTarget& t : p.targets) {
    Json jt;
    const Box& b = t.detection.box;
    jt["box"] = {b[0], b[1], b[2], b[3]};
    jt["score"] = t.detection.score;
    if (t.radar_point_count > 0) {
      jt["range_m"] = t.range_m;
      jt["radial_velocity_mps"] = t.radial_velocity_mps;
    }
    jt["radar_point_count"] = t.radar_point_count;
    targets.push_back(std::move(jt));
  }
  j["targets"] = std::move(targets);
  j["mask"] = p.mask.empty() ? Json(nullptr) : data::RleToJson(p.mask);
  return j.dump();
}

absl::StatusOr<Prediction> ParsePrediction(std::string_view line) {
  Json j = Json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError("not valid JSON");
  if (!j.is_object()) return absl::InvalidArgumentError("expected a JSON object");
  Prediction p;
  auto id = j.find("id");
  if (id == j.end() || !id->is_string()) return FieldError("id", "expected a string");
  p.id = id->get<std::string>();
  auto targets = j.find("targets");
  if (targets != j.end() && !targets->is_null()) {
    if (!targets->is_array()) return FieldError("targets", "expected an array");
    for (size_t i = 0; i < targets->size(); ++i) {
      POTAMOI_CLIENT_ASSIGN_OR_RETURN(PredictedTarget t,
                                      ParseTarget((*targets)[i], absl::StrCat("targets[", i, "]")));
      p.targets.push_back(t);
    }
  }
  auto mask = j.find("mask");
  if (mask != j.end() && !mask->is_null()) {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(p.mask, data::RleFromJson(*mask, "mask"));
  }
  return p;
}

absl::StatusOr<std::vector<Prediction>> ReadPredictions(const std::filesystem::path& path) {
  // Read whole: a directory or a read error mid-file is an error, not the end of the
  // predictions (an ifstream opens a directory and reads it as empty).
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(const std::string text, data::ReadFile(path));
  std::vector<Prediction> out;
  std::set<std::string> seen;
  const std::string_view all(text);
  int line_no = 0;
  for (size_t begin = 0; begin < all.size();) {
    const size_t end = std::min(all.find('\n', begin), all.size());
    const std::string_view line = all.substr(begin, end - begin);
    begin = end + 1;
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    absl::StatusOr<Prediction> p = ParsePrediction(line);
    if (!p.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path.string(), ":", line_no, ": ", p.status().message()));
    }
    if (!seen.insert(p->id).second) {
      return absl::InvalidArgumentError(
          absl::StrCat(path.string(), ":", line_no, ": id '", p->id, "' repeated"));
    }
    out.push_back(*std::move(p));
  }
  return out;
}

absl::Status WritePredictions(const std::filesystem::path& path,
                              const std::vector<Prediction>& predictions) {
  std::string text;
  for (const Prediction& p : predictions) absl::StrAppend(&text, FormatPrediction(p), "\n");
  return data::WriteFileAtomically(path, text);
}

}  // namespace potamoi::client::eval
