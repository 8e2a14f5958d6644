#include "client/commands/command.h"

#include <cmath>
#include <cstdlib>

#include "absl/strings/cord.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/internal/status_macros.h"

namespace potamoi::client {

namespace {

// Well-formed UTF-8: no stray continuation bytes, overlong forms, surrogates or code points
// past U+10FFFF.
bool IsValidUtf8(std::string_view s) {
  static constexpr char32_t kSmallest[] = {0, 0x80, 0x800, 0x10000};
  for (size_t i = 0; i < s.size();) {
    const auto lead = static_cast<unsigned char>(s[i]);
    int tail = 0;  // continuation bytes after the lead byte
    if (lead >= 0x80) {
      if ((lead & 0xE0) == 0xC0) {
        tail = 1;
      } else if ((lead & 0xF0) == 0xE0) {
        tail = 2;
      } else if ((lead & 0xF8) == 0xF0) {
        tail = 3;
      } else {
        return false;
      }
    }
    if (s.size() - i <= static_cast<size_t>(tail)) return false;
    char32_t cp = lead & (0x7F >> tail);
    for (int k = 1; k <= tail; ++k) {
      const auto b = static_cast<unsigned char>(s[i + k]);
      if ((b & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (b & 0x3F);
    }
    if (cp < kSmallest[tail] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += tail + 1;
  }
  return true;
}

constexpr char kUsageErrorPayload[] = "type.potamoi.dev/client.UsageError";

}  // namespace

absl::Status UsageError(const std::string& message) {
  absl::Status s = absl::InvalidArgumentError(message);
  s.SetPayload(kUsageErrorPayload, absl::Cord());
  return s;
}

bool IsUsageError(const absl::Status& s) { return s.GetPayload(kUsageErrorPayload).has_value(); }

const CLI::Validator kUtf8Text(
    [](std::string& s) { return IsValidUtf8(s) ? std::string() : std::string("not valid UTF-8"); },
    "UTF-8");

namespace {

// A check of an option's number; text that is no number at all is left to the option's own
// conversion error.
CLI::Validator NumberCheck(bool (*accepts)(double), const char* refusal, const char* name) {
  return CLI::Validator(
      [accepts, refusal](std::string& s) {
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        return end == s.c_str() || accepts(v) ? std::string() : std::string(refusal);
      },
      name);
}

// The server takes 0 (the model's threshold) or a score below 1: a box scored 1 is no box
// a sigmoid gives, so 1 would only ever return nothing. Checked as the float it is sent
// as: 0.99999999 rounds to 1 (refused by the server), 1e-50 to 0 (the model's threshold).
const CLI::Validator kScoreThreshold = NumberCheck(
    [](double v) {
      if (!(v >= 0 && v < 1)) return false;
      const float sent = static_cast<float>(v);
      return sent < 1 && (v == 0 || sent > 0);
    },
    "not in [0, 1) as a float", "[0, 1)");

}  // namespace

const CLI::Validator kFiniteNumber =
    NumberCheck([](double v) { return std::isfinite(v); }, "not a finite number", "FINITE");

void AddGroundOptionFlags(CLI::App* app, GroundOptionFlags* flags) {
  app->add_option("--score-threshold", flags->score_threshold,
                  "minimum box score in (0, 1); 0 = the model's (info: score_threshold)")
      ->check(kFiniteNumber)
      ->check(kScoreThreshold)
      ->capture_default_str();
  app->add_option("--max-targets", flags->max_targets,
                  "at most this many targets (up to 300); 0 = server default")
      ->check(CLI::Range(0u, 300u))
      ->capture_default_str();
  app->add_option("--mask-output", flags->mask_output, "masks to return")
      ->check(CLI::IsMember({"none", "union", "per-target"}));
  app->add_option("--nms-iou", flags->nms_iou,
                  "NMS IoU threshold; 0 = the model's (info: nms_iou_threshold)")
      ->check(kFiniteNumber)
      ->check(CLI::Range(0.0f, 1.0f));
  app->add_option("--mask-threshold", flags->mask_threshold,
                  "mask foreground probability in (0, 1); 0 = the model's")
      ->check(kFiniteNumber)
      ->check(CLI::Range(0.0f, 0.999999f));
  app->add_option("--radar-region", flags->radar_region,
                  "radar points a target's range comes from: box (default) or mask")
      ->check(CLI::IsMember({"box", "mask"}));
  // The daemon's prompt checks, each on (the default) or off (docs/api.md).
  struct Check {
    const char* option;
    std::string* flag;
    const char* what;
  };
  for (const Check& c :
       {Check{"--radar-check", &flags->radar_check,
              "check targets' radar range and motion against the prompt's"},
        Check{"--position-check", &flags->position_check,
              "check targets' place in the frame against the prompt's \"on the left\", "
              "\"leftmost\"..."},
        Check{"--color-check", &flags->color_check,
              "check targets' pixels against the colour the prompt names"},
        Check{"--count-check", &flags->count_check,
              "lower the targets after the k best when the prompt names k (\"the boat\": "
              "one)"},
        Check{"--nested", &flags->nested,
              "lower boxes lying mostly inside a larger, about as well scored box"}}) {
    app->add_option(c.option, *c.flag, std::string(c.what) + ": on (default) or off")
        ->check(CLI::IsMember({"on", "off"}));
  }
}

v1::GroundOptions ToGroundOptions(const GroundOptionFlags& flags) {
  v1::GroundOptions o;
  o.set_score_threshold(flags.score_threshold);
  o.set_max_targets(flags.max_targets);
  o.set_nms_iou_threshold(flags.nms_iou);
  o.set_mask_threshold(flags.mask_threshold);
  if (flags.mask_output == "none") {
    o.set_mask_output(v1::MASK_OUTPUT_NONE);
  } else if (flags.mask_output == "per-target") {
    o.set_mask_output(v1::MASK_OUTPUT_PER_TARGET);
  } else {
    o.set_mask_output(v1::MASK_OUTPUT_UNION);
  }
  o.set_radar_region(flags.radar_region == "mask" ? v1::RADAR_REGION_MASK : v1::RADAR_REGION_BOX);
  o.set_radar_check(flags.radar_check == "off" ? v1::RADAR_CHECK_OFF : v1::RADAR_CHECK_ON);
  o.set_position_check(flags.position_check == "off" ? v1::POSITION_CHECK_OFF
                                                     : v1::POSITION_CHECK_ON);
  o.set_color_check(flags.color_check == "off" ? v1::COLOR_CHECK_OFF : v1::COLOR_CHECK_ON);
  o.set_count_check(flags.count_check == "off" ? v1::COUNT_CHECK_OFF : v1::COUNT_CHECK_ON);
  o.set_nested_suppression(flags.nested == "off" ? v1::NESTED_SUPPRESSION_OFF
                                                 : v1::NESTED_SUPPRESSION_ON);
  return o;
}

absl::StatusOr<std::unique_ptr<rpc::Connection>> Connect(const GlobalOptions& global, int wait_ms) {
  absl::StatusOr<std::unique_ptr<rpc::Connection>> created =
      rpc::Connection::Create(global.connection);
  // Create refuses flag combinations (--cert without --key, --ca without --tls) with
  // INVALID_ARGUMENT before it connects: usage errors, exit 2.
  if (absl::IsInvalidArgument(created.status())) {
    return UsageError(std::string(created.status().message()));
  }
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(std::unique_ptr<rpc::Connection> c, std::move(created));
  // --wait-ready-ms, when given, is the whole bound on waiting for the server (a daemon
  // still starting is not listening yet).
  if (global.wait_ready_ms > 0) wait_ms = 0;
  if (wait_ms > 0 && !c->WaitForReady(std::chrono::milliseconds(wait_ms))) {
    return absl::UnavailableError(absl::StrCat("cannot connect to ",
                                               absl::StrJoin(global.connection.targets, ", "),
                                               " within ", wait_ms, " ms"));
  }
  if (global.wait_ready_ms > 0) {
    POTAMOI_CLIENT_RETURN_IF_ERROR(
        c->WaitUntilServing(std::chrono::milliseconds(global.wait_ready_ms)));
  }
  return c;
}

absl::Status FromGrpc(const grpc::Status& s, const std::string& what) {
  if (s.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()),
                      absl::StrCat(what, ": ", s.error_message()));
}

}  // namespace potamoi::client
