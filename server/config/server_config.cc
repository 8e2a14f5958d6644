#include "server/config/server_config.h"

#include <cmath>
#include <iostream>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/strip.h"
#include "data/file_io.h"

extern char** environ;

namespace potamoi::server {
namespace {

// "max-batch-size" -> "POTAMOI_MAX_BATCH_SIZE"
std::string EnvName(const std::string& flag) {
  return "POTAMOI_" + absl::AsciiStrToUpper(absl::StrReplaceAll(flag, {{"-", "_"}}));
}

// Adds --<name> bound to `value` with its environment variable shown in --help.
template <typename T>
CLI::Option* Flag(CLI::App& app, const std::string& name, T& value, const std::string& help,
                  const std::string& group) {
  return app.add_option("--" + name, value, help)
      ->envname(EnvName(name))
      ->capture_default_str()
      ->group(group);
}

// --<name> and --no-<name>. The default goes in the help text: the "{false}" CLI11 shows
// beside the names is the value --no-<name> sets, and read as the default.
CLI::Option* BoolFlag(CLI::App& app, const std::string& name, bool& value, const std::string& help,
                      const std::string& group) {
  return app
      .add_flag("--" + name + ",!--no-" + name, value,
                help + (value ? " (default: on)" : " (default: off)"))
      ->envname(EnvName(name))
      ->group(group);
}

// Options for which an empty value is a setting, not "unset": POTAMOI_METRICS_LISTEN=""
// turns the endpoint off as --metrics-listen="" does.
bool EmptyIsAValue(const CLI::Option& opt) { return opt.get_lnames().front() == "metrics-listen"; }

void AddFlags(CLI::App& app, ServerConfig& c) {
  const std::string ep = "Endpoints", model = "Model", batch = "Batching", limits = "Limits",
                    ka = "Keepalive", sec = "Security", log = "Logging", power = "Power";
  Flag(app, "listen", c.listen, "gRPC address (host:port)", ep);
  Flag(app, "metrics-listen", c.metrics_listen,
       "HTTP address for /metrics (host:port; port 0 = any; empty = off)", ep);
  Flag(app, "shutdown-grace-ms", c.shutdown_grace_ms,
       "On SIGTERM/SIGINT, time given to in-flight RPCs before they are cancelled", ep)
      ->check(CLI::Range(int64_t{0}, int64_t{24} * 3600 * 1000));

  Flag(app, "model", c.model_path, "Model file (.safetensors from tools/reference/export.py)",
       model);
  Flag(app, "instances", c.instances, "Engine instances (batches running at once)", model)
      ->check(CLI::Range(1, 256));
  Flag(app, "threads-per-instance", c.threads_per_instance, "Intra-op threads per instance", model)
      ->check(CLI::Range(1, 256));
  Flag(app, "prep-threads", c.prep_threads, "Preprocessing (decode/resize/tokenise) workers", model)
      ->check(CLI::Range(1, 256));
  BoolFlag(app, "warmup", c.warmup, "Run one batch per instance before reporting SERVING", model);
  Flag(app, "prompt-cache-entries", c.prompt_cache_entries,
       "Text-encoding LRU cache size (0 = off)", model)
      ->check(CLI::NonNegativeNumber);

  Flag(app, "max-batch-size", c.max_batch_size, "Largest batch", batch)->check(CLI::Range(1, 1024));
  Flag(app, "max-queue-delay-us", c.max_queue_delay_us,
       "Longest wait of the oldest queued request before its batch closes", batch)
      ->check(CLI::NonNegativeNumber);
  Flag(app, "max-queue-size", c.max_queue_size,
       "Batch queue bound; beyond it requests get RESOURCE_EXHAUSTED", batch)
      ->check(CLI::Range(1, 1'000'000));
  Flag(app, "prep-queue-size", c.prep_queue_size,
       "Preprocessing queue bound; beyond it requests get RESOURCE_EXHAUSTED", batch)
      ->check(CLI::Range(1, 1'000'000));
  Flag(app, "stream-priority-boost-ms", c.stream_priority_boost_ms,
       "Stream frames rank as if they had arrived this much earlier (aging bound for bulk)", batch)
      ->check(CLI::NonNegativeNumber);
  Flag(app, "stream-max-queued-frames", c.stream_max_queued_frames,
       "Upper bound on a stream's max_queued_frames (DROP_POLICY_QUEUE)", batch)
      // A stream stops reading at 256 frames unanswered or unwritten (its backpressure):
      // a larger bound could never answer RESOURCE_EXHAUSTED.
      ->check(CLI::Range(1, 255));

  Flag(app, "max-receive-message-bytes", c.max_receive_message_bytes,
       "Largest request message (gRPC's default is 4 MiB)", limits)
      ->check(CLI::Range(int64_t{1024}, int64_t{1} << 31));
  Flag(app, "max-send-message-bytes", c.max_send_message_bytes, "Largest response message", limits)
      ->check(CLI::Range(int64_t{1024}, int64_t{1} << 31));
  Flag(app, "max-image-pixels", c.max_image_pixels, "Largest image (width x height)", limits)
      ->check(CLI::PositiveNumber);
  Flag(app, "max-prompt-chars", c.max_prompt_chars, "Longest prompt in characters", limits)
      ->check(CLI::PositiveNumber);
  Flag(app, "max-radar-points", c.max_radar_points, "Most radar points in one frame", limits)
      ->check(CLI::PositiveNumber);
  Flag(app, "max-concurrent-streams", c.max_concurrent_streams,
       "Concurrent RPCs per client connection (HTTP/2 streams)", limits)
      ->check(CLI::PositiveNumber);

  Flag(app, "keepalive-time-ms", c.keepalive_time_ms,
       "Ping an idle client connection after this long", ka)
      ->check(CLI::PositiveNumber);
  Flag(app, "keepalive-timeout-ms", c.keepalive_timeout_ms,
       "Close the connection if a ping is not acknowledged within this", ka)
      ->check(CLI::PositiveNumber);
  Flag(app, "keepalive-min-ping-interval-ms", c.keepalive_min_ping_interval_ms,
       "Clients may ping at most this often; faster pings get GOAWAY", ka)
      ->check(CLI::NonNegativeNumber);
  BoolFlag(app, "keepalive-permit-without-calls", c.keepalive_permit_without_calls,
           "Accept client pings on connections with no RPC in flight", ka);
  Flag(app, "max-connection-idle-ms", c.max_connection_idle_ms,
       "Close connections idle this long (0 = never)", ka)
      ->check(CLI::NonNegativeNumber);
  Flag(app, "max-connection-age-ms", c.max_connection_age_ms,
       "Close connections this old, to rebalance behind a load balancer (0 = never)", ka)
      ->check(CLI::NonNegativeNumber);
  Flag(app, "max-connection-age-grace-ms", c.max_connection_age_grace_ms,
       "Time for RPCs to finish on a connection closed for age", ka)
      ->check(CLI::NonNegativeNumber);

  Flag(app, "tls-cert", c.tls_cert, "Server certificate chain (PEM); enables TLS", sec);
  Flag(app, "tls-key", c.tls_key, "Server private key (PEM)", sec);
  Flag(app, "tls-client-ca", c.tls_client_ca,
       "CA bundle (PEM) for client certificates; makes TLS mutual (required and verified)", sec);
  Flag(app, "auth-token", c.auth_token,
       "Require 'authorization: Bearer <token>' on every Grounding RPC (prefer the file)", sec);
  Flag(app, "auth-token-file", c.auth_token_file, "Read the bearer token from this file", sec);

  Flag(app, "log-format", c.log_format, "text or json (one object per line)", log)
      ->check(CLI::IsMember({"text", "json"}));
  Flag(app, "log-level", c.log_level, "trace, debug, info, warn, error, critical or off", log)
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));

  Flag(app, "power-source", c.power_source,
       "auto (RAPL if readable, else the CPU model), rapl or cpu_model", power)
      ->check(CLI::IsMember({"auto", "rapl", "cpu_model"}));
  Flag(app, "power-sysfs-root", c.power_sysfs_root, "powercap sysfs directory", power);
  Flag(app, "power-watts-per-core", c.power_watts_per_core, "CPU model: watts per fully busy core",
       power)
      ->check(CLI::NonNegativeNumber);
  Flag(app, "power-idle-watts", c.power_idle_watts, "CPU model: watts drawn while idle", power)
      ->check(CLI::NonNegativeNumber);
  Flag(app, "power-poll-ms", c.power_poll_ms, "Power sampling interval", power)
      ->check(CLI::Range(int64_t{10}, int64_t{3'600'000}));
}

}  // namespace

std::map<std::string, std::string> Environment() {
  std::map<std::string, std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    std::string kv(*e);
    if (kv.rfind("POTAMOI_", 0) != 0) continue;
    const size_t eq = kv.find('=');
    if (eq != std::string::npos) env[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  return env;
}

ParseResult ParseServerConfig(int argc, const char* const* argv,
                              const std::map<std::string, std::string>& env) {
  ServerConfig config;
  CLI::App app("potamoi-server: waterway visual grounding over gRPC", "potamoi-server");
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app.set_config("--config", "", "Config file (TOML or INI); flags and POTAMOI_* override it")
      ->envname("POTAMOI_CONFIG");
  app.get_config_formatter_base()->quoteCharacter('"', '\'');
  AddFlags(app, config);
  app.footer(
      "Precedence: flags > POTAMOI_* environment > --config file > defaults.\n"
      "Signals: SIGTERM/SIGINT drain in-flight RPCs for --shutdown-grace-ms, then exit 0; a "
      "second\n"
      "one during the drain exits at once (128 + the signal).");

  // Environment values go in as flags placed before the real ones: TakeLast lets the
  // command line win, and CLI11 fills from the config file only what is still unset.
  std::vector<std::string> args = {argc > 0 ? argv[0] : "potamoi-server"};
  for (const CLI::Option* opt : app.get_options()) {
    const std::string& ename = opt->get_envname();
    if (ename.empty() || opt->get_lnames().empty()) continue;
    auto it = env.find(ename);
    if (it == env.end()) continue;
    if (!it->second.empty()) {
      args.push_back("--" + opt->get_lnames().front() + "=" + it->second);
    } else if (EmptyIsAValue(*opt)) {
      // CLI11 reads "--name=" as a missing value; the value as its own argument is "".
      args.push_back("--" + opt->get_lnames().front());
      args.emplace_back();
    }
  }
  for (int i = 1; i < argc; ++i) args.emplace_back(argv[i]);
  std::vector<const char*> cargs;
  for (const auto& a : args) cargs.push_back(a.c_str());

  try {
    app.parse(static_cast<int>(cargs.size()), cargs.data());
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; any bad flag 2, as every other refused setting (CLI11's
    // own codes, 105 or 109, would say nothing more to a supervisor).
    return {std::nullopt, app.exit(e) == 0 ? 0 : 2};
  }
  if (auto* opt = app.get_config_ptr(); opt != nullptr && opt->count() > 0) {
    config.config_file = opt->as<std::string>();
  }
  if (!config.auth_token_file.empty()) {
    // Which one wins would be a guess: the operator named two tokens.
    if (!config.auth_token.empty()) {
      std::cerr << "potamoi-server: --auth-token and --auth-token-file (or their POTAMOI_ "
                   "variables) are both set; give one\n";
      return {std::nullopt, 2};
    }
    auto token = data::ReadTokenFile(config.auth_token_file, "--auth-token-file");
    if (!token.ok()) {
      std::cerr << "potamoi-server: " << token.status().message() << "\n";
      return {std::nullopt, 2};
    }
    config.auth_token = *token;
  }
  if (absl::Status s = Validate(config); !s.ok()) {
    std::cerr << "potamoi-server: " << s.message() << "\n";
    return {std::nullopt, 2};
  }
  return {config, 0};
}

absl::Status Validate(const ServerConfig& c) {
  if (c.listen.empty()) return absl::InvalidArgumentError("--listen must not be empty");
  // No client could send a token with other bytes: every call would be refused.
  if (absl::Status s = data::CheckTokenText(c.auth_token, "--auth-token"); !s.ok()) return s;
  if (c.tls_cert.empty() != c.tls_key.empty()) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
  }
  if (!c.tls_client_ca.empty() && c.tls_cert.empty()) {
    return absl::InvalidArgumentError("--tls-client-ca (mutual TLS) needs --tls-cert/--tls-key");
  }
  if (c.keepalive_min_ping_interval_ms > c.keepalive_time_ms) {
    return absl::InvalidArgumentError(
        absl::StrCat("--keepalive-min-ping-interval-ms (", c.keepalive_min_ping_interval_ms,
                     ") should not exceed --keepalive-time-ms (", c.keepalive_time_ms, ")"));
  }
  // CLI11's range checks let NaN through (every comparison with it is false), and a NaN
  // here would make every answer's energy NaN.
  for (const auto& [flag, watts] : {std::pair{"--power-watts-per-core", c.power_watts_per_core},
                                    std::pair{"--power-idle-watts", c.power_idle_watts}}) {
    if (!std::isfinite(watts) || watts < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(flag, ": expected a finite number >= 0, got ", watts));
    }
  }
  if (c.max_queue_size < c.max_batch_size) {
    return absl::InvalidArgumentError(absl::StrCat("--max-queue-size (", c.max_queue_size,
                                                   ") must be >= --max-batch-size (",
                                                   c.max_batch_size, ")"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> ReadTextFile(const std::string& path, const std::string& what) {
  absl::StatusOr<std::string> text = data::ReadFile(path);
  if (!text.ok())
    return absl::Status(text.status().code(), absl::StrCat(what, ": ", text.status().message()));
  return text;
}

std::string Describe(const ServerConfig& c) {
  return absl::StrCat(
      "listen=", c.listen, " metrics=", c.metrics_listen.empty() ? "off" : c.metrics_listen,
      " model=", c.model_path, " instances=", c.instances, "x", c.threads_per_instance,
      " prep_threads=", c.prep_threads, " max_batch=", c.max_batch_size,
      " max_delay_us=", c.max_queue_delay_us, " queue=", c.max_queue_size,
      " max_recv=", c.max_receive_message_bytes, " tls=", c.tls_cert.empty() ? "off" : "on",
      c.tls_client_ca.empty() ? "" : "(mutual)", " auth=", c.auth_token.empty() ? "off" : "bearer",
      " power=", c.power_source, " log=", c.log_format, "/", c.log_level);
}

}  // namespace potamoi::server
