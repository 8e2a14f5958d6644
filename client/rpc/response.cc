#include "client/rpc/response.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string>

#include "absl/strings/str_cat.h"
#include "client/internal/status_macros.h"
#include "google/protobuf/util/json_util.h"

namespace potamoi::client::rpc {
namespace {

// The double nearest the float's shortest decimal form (0.9f -> 0.9, not
// 0.899999976...), so predictions files read like the server's answers and every reader
// parses the same value.
double Widen(float f) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), f);
  return std::strtod(std::string(buf, r.ptr).c_str(), nullptr);
}

}  // namespace

absl::StatusOr<data::RleMask> MaskFromProto(const v1::RleMask& mask) {
  data::RleMask out;
  if (mask.height() == 0 && mask.width() == 0 && mask.counts().empty()) return out;
  out.height = static_cast<int>(mask.height());
  out.width = static_cast<int>(mask.width());
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(out.counts, data::DecompressCounts(mask.counts()));
  POTAMOI_CLIENT_RETURN_IF_ERROR(data::Validate(out));
  return out;
}

absl::StatusOr<eval::Prediction> ToPrediction(const std::string& id,
                                              const v1::GroundResponse& response) {
  eval::Prediction p;
  p.id = id;
  for (const v1::Target& t : response.targets()) {
    eval::PredictedTarget pt;
    pt.detection.box = {Widen(t.box().x1()), Widen(t.box().y1()), Widen(t.box().x2()),
                        Widen(t.box().y2())};
    pt.detection.score = Widen(t.score());
    pt.radar_point_count = static_cast<int>(t.radar_point_count());
    pt.range_m = Widen(t.range_m());
    pt.radial_velocity_mps = Widen(t.radial_velocity_mps());
    // A score or box that is not a number cannot be ranked or matched (and would not
    // survive the predictions file): the answer is malformed, not a detection.
    const auto& b = pt.detection.box;
    if (!std::isfinite(pt.detection.score) || !std::isfinite(b[0]) || !std::isfinite(b[1]) ||
        !std::isfinite(b[2]) || !std::isfinite(b[3])) {
      return absl::InvalidArgumentError(absl::StrCat(
          "sample '", id, "': response target ", p.targets.size(), ": non-finite score or box"));
    }
    p.targets.push_back(pt);
  }
  absl::StatusOr<data::RleMask> mask = MaskFromProto(response.mask());
  if (!mask.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("sample '", id, "': response mask: ", mask.status().message()));
  }
  p.mask = *std::move(mask);
  return p;
}

std::string MessageToJson(const google::protobuf::Message& message, bool pretty) {
  google::protobuf::util::JsonPrintOptions o;
  o.add_whitespace = pretty;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  std::string out;
  // Serialising a well-formed message cannot fail; an error would leave `out` empty.
  (void)google::protobuf::util::MessageToJsonString(message, &out, o);
  return out;
}

}  // namespace potamoi::client::rpc
