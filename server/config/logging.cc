#include "server/config/logging.h"

#include <memory>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/time.h"
#include "spdlog/pattern_formatter.h"
#include "spdlog/sinks/stdout_sinks.h"
#include "spdlog/spdlog.h"

namespace potamoi::server {
namespace {

void AppendJsonString(std::string& out, std::string_view s) {
  out += '"';
  for (unsigned char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (c < 0x20) {
          out += absl::StrFormat("\\u%04x", c);
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  out += '"';
}

class JsonFormatter final : public spdlog::formatter {
 public:
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    const auto level = spdlog::level::to_string_view(msg.level);
    const int64_t micros =
        std::chrono::duration_cast<std::chrono::microseconds>(msg.time.time_since_epoch()).count();
    const std::string line = FormatJsonLogLine(std::string(level.data(), level.size()),
                                               std::string(msg.payload.data(), msg.payload.size()),
                                               micros, msg.thread_id);
    dest.append(line.data(), line.data() + line.size());
  }
  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<JsonFormatter>();
  }
};

}  // namespace

std::string FormatJsonLogLine(const std::string& level, const std::string& message,
                              int64_t unix_micros, size_t thread_id) {
  std::string out = "{\"ts\":\"";
  out += absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", absl::FromUnixMicros(unix_micros),
                          absl::UTCTimeZone());
  out += "\",\"level\":";
  AppendJsonString(out, level);
  out += absl::StrCat(",\"thread\":", thread_id);
  std::string_view msg = message;
  if (msg.rfind("rid=", 0) == 0) {
    const size_t space = msg.find(' ');
    const std::string_view rid =
        msg.substr(4, space == std::string_view::npos ? std::string_view::npos : space - 4);
    out += ",\"request_id\":";
    AppendJsonString(out, rid);
    msg = space == std::string_view::npos ? std::string_view() : msg.substr(space + 1);
  }
  out += ",\"msg\":";
  AppendJsonString(out, msg);
  out += "}\n";
  return out;
}

absl::Status SetupLogging(const std::string& format, const std::string& level) {
  const auto lvl = spdlog::level::from_str(level);
  if (lvl == spdlog::level::off && level != "off") {
    return absl::InvalidArgumentError(absl::StrCat("unknown log level '", level, "'"));
  }
  auto logger = std::make_shared<spdlog::logger>("potamoi",
                                                 std::make_shared<spdlog::sinks::stderr_sink_mt>());
  if (format == "json") {
    logger->set_formatter(std::make_unique<JsonFormatter>());
  } else if (format == "text") {
    logger->set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ [%t] %v");
  } else {
    return absl::InvalidArgumentError(absl::StrCat("unknown log format '", format, "'"));
  }
  logger->set_level(lvl);
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(std::move(logger));
  return absl::OkStatus();
}

}  // namespace potamoi::server
