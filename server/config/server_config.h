// Everything the daemon can be told, and where it comes from. Precedence, highest first:
// command-line flags, POTAMOI_* environment variables, the --config file (TOML or INI,
// CLI11's format: `max-batch-size = 8`), then the defaults below. `potamoi-server --help`
// lists every flag with its environment variable and default; docs/server.md explains them.
//
//   ParseResult r = ParseServerConfig(argc, argv, Environment());
//   if (!r.config) return r.exit_code;       // --help (0) or a bad flag (non-zero)
//   const ServerConfig& config = *r.config;
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace potamoi::server {

struct ServerConfig {
  // Endpoints.
  std::string listen = "127.0.0.1:50051";         // gRPC
  std::string metrics_listen = "127.0.0.1:9464";  // HTTP /metrics; "" disables

  // Model and execution.
  std::string model_path;        // .safetensors from tools/reference/export.py
  int instances = 1;             // engine instances = batches executing at once
  int threads_per_instance = 1;  // intra-op threads of each instance
  int prep_threads = 2;          // decode/preprocess workers (Engine::Prepare)
  bool warmup = true;            // run one batch per instance before SERVING

  // Batching.
  int max_batch_size = 8;
  int64_t max_queue_delay_us = 2000;
  int max_queue_size = 64;   // batch queue bound -> RESOURCE_EXHAUSTED
  int prep_queue_size = 64;  // preprocessing queue bound -> RESOURCE_EXHAUSTED
  int64_t stream_priority_boost_ms = 50;
  int stream_max_queued_frames = 64;  // cap on a stream's max_queued_frames

  // Limits.
  int64_t max_receive_message_bytes = 64ll << 20;
  int64_t max_send_message_bytes = 64ll << 20;
  int64_t max_image_pixels = 40'000'000;
  int max_prompt_chars = 4096;
  // A 4D radar frame holds hundreds to a few thousand points; each answered target's range
  // scans them all, so this bounds the post-processing one request can cause.
  int max_radar_points = 65'536;
  int prompt_cache_entries = 256;
  int max_concurrent_streams = 128;  // HTTP/2 streams per connection

  // Keepalive (gRPC core channel args; docs/server.md explains the choice).
  int64_t keepalive_time_ms = 60'000;
  int64_t keepalive_timeout_ms = 20'000;
  int64_t keepalive_min_ping_interval_ms = 10'000;
  bool keepalive_permit_without_calls = true;
  int64_t max_connection_idle_ms = 0;  // 0 = never
  int64_t max_connection_age_ms = 0;   // 0 = never
  int64_t max_connection_age_grace_ms = 30'000;

  // Shutdown.
  int64_t shutdown_grace_ms = 10'000;

  // Security.
  std::string tls_cert;  // PEM; with tls_key enables TLS
  std::string tls_key;
  std::string tls_client_ca;  // PEM CA; requires and verifies client certificates (mTLS)
  std::string auth_token;     // bearer token; "" = no check
  std::string auth_token_file;

  // Logging.
  std::string log_format = "text";  // text | json
  std::string log_level = "info";   // trace debug info warn error critical off

  // Power.
  std::string power_source = "auto";  // auto | rapl | cpu_model
  std::string power_sysfs_root = "/sys/class/powercap";
  double power_watts_per_core = 10.0;
  double power_idle_watts = 0.0;
  int64_t power_poll_ms = 1000;

  std::string config_file;
};

struct ParseResult {
  std::optional<ServerConfig> config;  // set when the daemon should run
  int exit_code = 0;                   // otherwise: 0 after --help, non-zero on error
};

// Parses flags, then `env` (POTAMOI_<FLAG_NAME>, e.g. POTAMOI_MAX_BATCH_SIZE), then the
// config file. Help and errors are printed to stdout / stderr. Reads the token file and
// validates the result (Validate) before returning a config.
ParseResult ParseServerConfig(int argc, const char* const* argv,
                              const std::map<std::string, std::string>& env);

// The process environment's POTAMOI_* variables.
std::map<std::string, std::string> Environment();

// InvalidArgument naming the first inconsistent setting.
absl::Status Validate(const ServerConfig& config);

// The whole file (data::ReadFile), its error prefixed with `what` (a flag, say).
absl::StatusOr<std::string> ReadTextFile(const std::string& path, const std::string& what);

// One line for the start-up log; secrets are redacted.
std::string Describe(const ServerConfig& config);

}  // namespace potamoi::server
