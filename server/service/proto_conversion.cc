#include "server/service/proto_conversion.h"

#include <cmath>
#include <span>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/strip.h"
#include "data/image_header.h"
#include "data/rle.h"
#include "engine/pre/rvp_map.h"
#include "engine/tokenizer/normalizer.h"

namespace potamoi::server {
namespace {

absl::Status ToImage(const v1::Image& image, const InputLimits& limits, engine::ImageView* out) {
  switch (image.data_case()) {
    case v1::Image::kEncoded: {
      if (image.encoded().empty()) return absl::InvalidArgumentError("image.encoded is empty");
      // Checked here, not only when the frame is prepared: a stream's newer frame replaces
      // the waiting one (DROP_POLICY_LATEST_ONLY) only if it can be decoded at all.
      if (!data::HasPngOrJpegSignature(image.encoded())) {
        return absl::InvalidArgumentError(
            absl::StrFormat("image.encoded: not a PNG or JPEG file (%d bytes, bad signature)",
                            image.encoded().size()));
      }
      // The header's size too (no decoding): a frame the engine would refuse for its size
      // or a truncated header must not replace a good waiting frame either.
      int width = 0, height = 0;
      if (absl::Status s = data::ReadImageHeaderSize(image.encoded(), &width, &height); !s.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat("image.encoded: ", absl::StripPrefix(s.message(), "image: ")));
      }
      if (width <= 0 || height <= 0) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "image.encoded: the file's header declares %d x %d pixels", width, height));
      }
      if (width > engine::kMaxImageSide || height > engine::kMaxImageSide) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "image.encoded: %d x %d (from the file's header) has a side longer than %d pixels",
            width, height, engine::kMaxImageSide));
      }
      if (int64_t{width} * height > limits.max_image_pixels) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "image.encoded: %d x %d = %d pixels (from the file's header) exceeds the limit of %d",
            width, height, int64_t{width} * height, limits.max_image_pixels));
      }
      out->format = engine::PixelFormat::kEncoded;
      out->bytes = {reinterpret_cast<const uint8_t*>(image.encoded().data()),
                    image.encoded().size()};
      return absl::OkStatus();
    }
    case v1::Image::kRaw: {
      const v1::RawImage& raw = image.raw();
      if (raw.width() == 0 || raw.height() == 0) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "image.raw: width and height must be > 0, got %d x %d", raw.width(), raw.height()));
      }
      if (raw.width() > engine::kMaxImageSide || raw.height() > engine::kMaxImageSide) {
        return absl::InvalidArgumentError(
            absl::StrFormat("image.raw: %d x %d has a side longer than %d pixels", raw.width(),
                            raw.height(), engine::kMaxImageSide));
      }
      // Unsigned: (2^32 - 1)^2 fits in 64 bits but not in a signed int64.
      const uint64_t pixels = uint64_t{raw.width()} * raw.height();
      if (pixels > static_cast<uint64_t>(limits.max_image_pixels)) {
        return absl::InvalidArgumentError(
            absl::StrFormat("image.raw: %d x %d = %d pixels exceeds the limit of %d", raw.width(),
                            raw.height(), pixels, limits.max_image_pixels));
      }
      if (raw.format() == v1::PIXEL_FORMAT_RGB8) {
        out->format = engine::PixelFormat::kRgb8;
      } else if (raw.format() == v1::PIXEL_FORMAT_BGR8) {
        out->format = engine::PixelFormat::kBgr8;
      } else {
        return absl::InvalidArgumentError(absl::StrFormat(
            "image.raw.format: expected PIXEL_FORMAT_RGB8 or PIXEL_FORMAT_BGR8, got %s",
            raw.format() == v1::PIXEL_FORMAT_UNSPECIFIED
                ? std::string("PIXEL_FORMAT_UNSPECIFIED")
                : absl::StrCat("unknown value ", static_cast<int>(raw.format()))));
      }
      const uint64_t expected = pixels * 3;  // pixels is capped above: no overflow
      if (raw.pixels().size() != expected) {
        return absl::InvalidArgumentError(
            absl::StrFormat("image.raw.pixels: expected %d * %d * 3 = %d bytes, got %d",
                            raw.width(), raw.height(), expected, raw.pixels().size()));
      }
      out->bytes = {reinterpret_cast<const uint8_t*>(raw.pixels().data()), raw.pixels().size()};
      out->width = static_cast<int>(raw.width());
      out->height = static_cast<int>(raw.height());
      return absl::OkStatus();
    }
    case v1::Image::DATA_NOT_SET:
      break;
  }
  return absl::InvalidArgumentError("image: set either image.encoded or image.raw");
}

absl::Status ToPoints(const v1::RadarPoints& radar, size_t max_points,
                      std::vector<engine::RadarPoint>* out) {
  const int stride = radar.has_range() ? 6 : 5;
  const int n = radar.packed_size();
  if (n % stride != 0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("radar.packed: %d floats is not a multiple of %d (x, y, z, v, p%s)", n,
                        stride, radar.has_range() ? ", range" : ""));
  }
  if (static_cast<size_t>(n / stride) > max_points) {
    return absl::InvalidArgumentError(
        absl::StrFormat("radar.packed: %d points exceeds the limit of %d", n / stride, max_points));
  }
  out->resize(n / stride);
  for (int i = 0, p = 0; i < n; i += stride, ++p) {
    engine::RadarPoint& pt = (*out)[p];
    pt.x = radar.packed(i);
    pt.y = radar.packed(i + 1);
    pt.z = radar.packed(i + 2);
    pt.velocity = radar.packed(i + 3);
    pt.power = radar.packed(i + 4);
    pt.range = radar.has_range() ? radar.packed(i + 5) : -1.0f;
  }
  return absl::OkStatus();
}

bool Given(const v1::Calibration& c) {
  return c.intrinsics_size() > 0 || c.radar_to_camera_size() > 0;
}

absl::Status ToCalibration(const v1::Calibration& c, const std::string& field,
                           engine::Calibration* out) {
  // The engine's checks (lengths, finite values, a singular K, T's bottom row), so a bad
  // calibration fails here, before queueing, and not at every frame's preprocessing.
  absl::StatusOr<engine::Calibration> calibration = engine::pre::MakeCalibration(
      std::span<const double>(c.intrinsics().data(), c.intrinsics_size()),
      std::span<const double>(c.radar_to_camera().data(), c.radar_to_camera_size()));
  if (!calibration.ok()) {
    // The engine names the fields from "calibration"; a stream's config is "config.calibration".
    return absl::InvalidArgumentError(
        absl::StrCat(field, absl::StripPrefix(calibration.status().message(), "calibration")));
  }
  *out = *calibration;
  return absl::OkStatus();
}

// An option whose values are <PREFIX>_UNSPECIFIED (0, the same as ON), _ON and _OFF.
template <class Enum>
absl::Status ReadOnOff(Enum value, Enum on, Enum off, std::string_view field,
                       std::string_view prefix, bool* out) {
  if (value == 0 || value == on || value == off) {
    *out = value != off;
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrFormat("%s: unknown value %d (expected %s_ON or %s_OFF)", field,
                      static_cast<int>(value), prefix, prefix));
}

}  // namespace

absl::Status CheckCalibration(const v1::Calibration& calibration, const std::string& field) {
  if (!Given(calibration)) return absl::OkStatus();
  engine::Calibration unused;
  return ToCalibration(calibration, field, &unused);
}

size_t Utf8Length(const std::string& text) {
  size_t n = 0;
  for (unsigned char c : text) {
    if ((c & 0xC0) != 0x80) ++n;  // count every byte that is not a continuation byte
  }
  return n;
}

absl::Status CheckPrompt(const std::string& prompt, const std::string& field,
                         const InputLimits& limits) {
  const size_t chars = Utf8Length(prompt);
  if (chars > limits.max_prompt_chars) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: %d characters exceeds the limit of %d",
                                                      field, chars, limits.max_prompt_chars));
  }
  // Blank is what the engine's own normalisation leaves empty: spaces of any kind
  // (U+3000, \v), control and combining characters, refused here, before such a prompt
  // can replace a stream's prompt or supersede its waiting frame.
  std::string normalized;
  if (!engine::tokenizer::NormalizeAlbertText(prompt, &normalized)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": not valid UTF-8"));
  }
  if (normalized.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, prompt.empty() ? ": must contain some text, got an empty prompt"
                              : ": must contain some text, got only spaces, control or "
                                "combining characters"));
  }
  return absl::OkStatus();
}

absl::Status CheckClientId(const std::string& id, const std::string& field) {
  constexpr size_t kMaxIdBytes = 128;
  if (id.size() > kMaxIdBytes) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %d bytes, more than the %d allowed", field, id.size(), kMaxIdBytes));
  }
  for (unsigned char c : id) {
    if (c < 0x21 || c > 0x7E) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s: only printable ASCII without spaces is allowed, got byte 0x%02x", field, c));
    }
  }
  return absl::OkStatus();
}

absl::Status ToEngineInput(const v1::Image& image, const v1::RadarPoints& radar,
                           const v1::Calibration& calibration, const std::string& prompt,
                           const InputLimits& limits, EngineInput* out,
                           const std::string& prompt_field, const std::string& calibration_field) {
  if (absl::Status s = ToImage(image, limits, &out->input.image); !s.ok()) return s;
  if (absl::Status s = ToPoints(radar, limits.max_radar_points, &out->points); !s.ok()) return s;
  if (Given(calibration)) {
    if (absl::Status s = ToCalibration(calibration, calibration_field, &out->input.calibration);
        !s.ok())
      return s;
  } else if (!out->points.empty()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: required when radar points are given (intrinsics: 9 or 12 values, "
                        "radar_to_camera: 16 values)",
                        calibration_field));
  }
  if (absl::Status s = CheckPrompt(prompt, prompt_field, limits); !s.ok()) return s;
  out->input.points = out->points;
  out->input.prompt = prompt;
  return absl::OkStatus();
}

absl::StatusOr<engine::RunOptions> ToRunOptions(const v1::GroundOptions& o) {
  engine::RunOptions r;
  if (o.score_threshold() < 0 || o.score_threshold() >= 1 || std::isnan(o.score_threshold())) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "options.score_threshold: expected 0 (the model's) or a value in (0, 1), got %g",
        o.score_threshold()));
  }
  if (o.nms_iou_threshold() < 0 || o.nms_iou_threshold() > 1 || std::isnan(o.nms_iou_threshold())) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "options.nms_iou_threshold: expected 0 (the model's) or a value in (0, 1], got %g",
        o.nms_iou_threshold()));
  }
  if (o.mask_threshold() < 0 || o.mask_threshold() >= 1 || std::isnan(o.mask_threshold())) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "options.mask_threshold: expected 0 (the model's) or a value in (0, 1), got %g",
        o.mask_threshold()));
  }
  r.mask_threshold = o.mask_threshold();
  r.score_threshold = o.score_threshold();
  r.nms_iou_threshold = o.nms_iou_threshold();
  if (o.max_targets() > kMaxTargetsPerAnswer) {
    return absl::InvalidArgumentError(
        absl::StrFormat("options.max_targets: expected 0 (100) or at most %d, got %d",
                        kMaxTargetsPerAnswer, o.max_targets()));
  }
  if (o.max_targets() > 0) r.max_targets = static_cast<int>(o.max_targets());
  switch (o.mask_output()) {
    case v1::MASK_OUTPUT_NONE:
      r.mask_mode = engine::MaskMode::kNone;
      break;
    case v1::MASK_OUTPUT_PER_TARGET:
      r.mask_mode = engine::MaskMode::kPerTarget;
      break;
    case v1::MASK_OUTPUT_UNSPECIFIED:
    case v1::MASK_OUTPUT_UNION:
      r.mask_mode = engine::MaskMode::kUnion;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrFormat(
          "options.mask_output: unknown value %d (expected MASK_OUTPUT_NONE, MASK_OUTPUT_UNION "
          "or MASK_OUTPUT_PER_TARGET)",
          static_cast<int>(o.mask_output())));
  }
  switch (o.radar_region()) {
    case v1::RADAR_REGION_UNSPECIFIED:
    case v1::RADAR_REGION_BOX:
      r.radar_region = engine::RadarRegion::kBox;
      break;
    case v1::RADAR_REGION_MASK:
      r.radar_region = engine::RadarRegion::kMask;
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrFormat("options.radar_region: unknown value %d (expected RADAR_REGION_BOX or "
                          "RADAR_REGION_MASK)",
                          static_cast<int>(o.radar_region())));
  }
  if (auto s = ReadOnOff(o.radar_check(), v1::RADAR_CHECK_ON, v1::RADAR_CHECK_OFF,
                         "options.radar_check", "RADAR_CHECK", &r.radar_check);
      !s.ok())
    return s;
  if (auto s = ReadOnOff(o.position_check(), v1::POSITION_CHECK_ON, v1::POSITION_CHECK_OFF,
                         "options.position_check", "POSITION_CHECK", &r.position_check);
      !s.ok())
    return s;
  if (auto s = ReadOnOff(o.color_check(), v1::COLOR_CHECK_ON, v1::COLOR_CHECK_OFF,
                         "options.color_check", "COLOR_CHECK", &r.color_check);
      !s.ok())
    return s;
  if (auto s = ReadOnOff(o.count_check(), v1::COUNT_CHECK_ON, v1::COUNT_CHECK_OFF,
                         "options.count_check", "COUNT_CHECK", &r.count_check);
      !s.ok())
    return s;
  if (auto s =
          ReadOnOff(o.nested_suppression(), v1::NESTED_SUPPRESSION_ON, v1::NESTED_SUPPRESSION_OFF,
                    "options.nested_suppression", "NESTED_SUPPRESSION", &r.nested_suppression);
      !s.ok())
    return s;
  return r;
}

namespace {

void FillRle(const data::RleMask& m, v1::RleMask* out) {
  out->set_height(static_cast<uint32_t>(m.height));
  out->set_width(static_cast<uint32_t>(m.width));
  out->set_counts(data::CompressCounts(m.counts));
}

void FillResponseOrThrow(const engine::GroundOutput& output, const ResponseTimings& t,
                         double energy_joules, const std::string& model_version,
                         const std::string& request_id, v1::GroundResponse* response) {
  for (const engine::GroundedTarget& g : output.targets) {
    v1::Target* target = response->add_targets();
    v1::Box* box = target->mutable_box();
    box->set_x1(g.box[0]);
    box->set_y1(g.box[1]);
    box->set_x2(g.box[2]);
    box->set_y2(g.box[3]);
    target->set_score(g.score);
    target->set_radar_point_count(static_cast<uint32_t>(g.radar_point_count));
    target->set_radar_mismatch(g.radar_mismatch);
    target->set_radar_outside_order(g.radar_outside_order);
    target->set_position_mismatch(g.position_mismatch);
    target->set_position_outside_order(g.position_outside_order);
    target->set_color_mismatch(g.color_mismatch);
    target->set_beyond_count(g.beyond_count);
    if (g.radar_point_count > 0) {
      target->set_range_m(g.range_m);
      target->set_radial_velocity_mps(g.radial_velocity_mps);
      target->set_radar_from_box(g.radar_from_box);
    }
    if (!g.mask.empty()) FillRle(g.mask, target->mutable_mask());
  }
  if (!output.mask.empty()) FillRle(output.mask, response->mutable_mask());
  v1::Timings* timings = response->mutable_timings();
  timings->set_queue_ms(t.queue_ms);
  timings->set_preprocess_ms(t.preprocess_ms);
  timings->set_inference_ms(t.inference_ms);
  timings->set_postprocess_ms(t.postprocess_ms);
  timings->set_batch_size(static_cast<uint32_t>(t.batch_size));
  timings->set_total_ms(t.total_ms);
  response->set_energy_joules(energy_joules);
  response->set_prompt_truncated(output.prompt_truncated);
  response->set_model_version(model_version);
  response->set_radar_points_dropped(static_cast<uint32_t>(output.points_dropped));
  response->set_request_id(request_id);
}

}  // namespace

absl::Status FillResponse(const engine::GroundOutput& output, const ResponseTimings& t,
                          double energy_joules, const std::string& model_version,
                          const std::string& request_id, v1::GroundResponse* response) {
  // Called where the call is answered: an exception here (out of memory for a large
  // answer) must become the answer, not skip it and leave the call open.
  try {
    FillResponseOrThrow(output, t, energy_joules, model_version, request_id, response);
  } catch (const std::exception& e) {
    response->Clear();
    return absl::InternalError(absl::StrCat("building the answer failed: ", e.what()));
  }
  return absl::OkStatus();
}

void FillModelInfo(const engine::ModelInfo& info, int max_batch_size, v1::ModelInfo* out) {
  out->set_name(info.name);
  out->set_version(info.version);
  out->set_config_json(info.config_json);
  out->set_input_width(static_cast<uint32_t>(info.input_width));
  out->set_input_height(static_cast<uint32_t>(info.input_height));
  out->set_parameters(info.parameters);
  out->set_macs_per_sample(info.macs_per_sample);
  out->set_max_tokens(static_cast<uint32_t>(info.max_tokens));
  out->set_vision_only(info.vision_only);
  out->set_mask_threshold(info.mask_threshold);
  out->set_nms_iou_threshold(info.nms_iou_threshold);
  out->set_score_threshold(info.score_threshold);
  for (const engine::ModuleCost& m : info.modules) {
    v1::ModuleCost* cost = out->add_modules();
    cost->set_name(m.name);
    cost->set_parameters(m.parameters);
    cost->set_macs(m.macs);
  }
  out->set_max_batch_size(static_cast<uint32_t>(max_batch_size));
}

}  // namespace potamoi::server
