// Flags, POTAMOI_* environment and the config file, with their precedence, validation,
// and the JSON log format.
#include "server/config/server_config.h"

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/config/logging.h"

namespace potamoi::server {
namespace {

using ::testing::HasSubstr;

ParseResult Parse(std::vector<std::string> args, std::map<std::string, std::string> env = {}) {
  args.insert(args.begin(), "potamoi-server");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  return ParseServerConfig(static_cast<int>(argv.size()), argv.data(), env);
}

std::string WriteFile(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(ServerConfig, Defaults) {
  ParseResult r = Parse({});
  ASSERT_TRUE(r.config.has_value());
  EXPECT_EQ(r.config->listen, "127.0.0.1:50051");
  EXPECT_EQ(r.config->max_receive_message_bytes, 64 << 20);
  EXPECT_EQ(r.config->max_batch_size, 8);
  EXPECT_TRUE(r.config->warmup);
}

TEST(ServerConfig, FlagsEnvironmentAndFilePrecedence) {
  const std::string file = WriteFile("potamoi.toml",
                                     "max-batch-size = 4\n"
                                     "instances = 3\n"
                                     "log-format = \"json\"\n"
                                     "max-queue-delay-us = 500\n");
  ParseResult r = Parse({"--config", file, "--max-batch-size", "16"},
                        {{"POTAMOI_MAX_BATCH_SIZE", "2"}, {"POTAMOI_INSTANCES", "5"}});
  ASSERT_TRUE(r.config.has_value());
  EXPECT_EQ(r.config->max_batch_size, 16) << "the flag beats env and file";
  EXPECT_EQ(r.config->instances, 5) << "env beats the file";
  EXPECT_EQ(r.config->log_format, "json") << "the file beats the default";
  EXPECT_EQ(r.config->max_queue_delay_us, 500);
  EXPECT_EQ(r.config->config_file, file);
}

TEST(ServerConfig, ConfigFileFromEnvironment) {
  const std::string file = WriteFile("env.toml", "prep-threads = 7\n");
  ParseResult r = Parse({}, {{"POTAMOI_CONFIG", file}});
  ASSERT_TRUE(r.config.has_value());
  EXPECT_EQ(r.config->prep_threads, 7);
}

TEST(ServerConfig, BooleanFlagsFromEnvironmentAndNegation) {
  ParseResult env = Parse({}, {{"POTAMOI_WARMUP", "false"}});
  ASSERT_TRUE(env.config.has_value());
  EXPECT_FALSE(env.config->warmup);
  ParseResult flag = Parse({"--no-warmup"});
  ASSERT_TRUE(flag.config.has_value());
  EXPECT_FALSE(flag.config->warmup);
}

// An empty POTAMOI_METRICS_LISTEN turns the endpoint off, as --metrics-listen="" does;
// other empty variables are unset (an empty number is not a setting).
TEST(ServerConfig, EmptyMetricsListenFromEnvironmentTurnsMetricsOff) {
  ParseResult off = Parse({}, {{"POTAMOI_METRICS_LISTEN", ""}, {"POTAMOI_MAX_BATCH_SIZE", ""}});
  ASSERT_TRUE(off.config.has_value());
  EXPECT_EQ(off.config->metrics_listen, "");
  EXPECT_EQ(off.config->max_batch_size, 8);
  ParseResult flag = Parse({"--metrics-listen", "127.0.0.1:0"}, {{"POTAMOI_METRICS_LISTEN", ""}});
  ASSERT_TRUE(flag.config.has_value());
  EXPECT_EQ(flag.config->metrics_listen, "127.0.0.1:0") << "the flag still wins";
}

TEST(ServerConfig, RejectsBadValues) {
  EXPECT_EQ(Parse({"--max-batch-size", "0"}).exit_code, 2);
  EXPECT_EQ(Parse({"--log-format", "xml"}).exit_code, 2);
  EXPECT_EQ(Parse({"--no-such-flag"}).exit_code, 2);
  EXPECT_EQ(Parse({"--auth-token", "caf\xc3\xa9"}).exit_code, 2) << "no client can send it";
  // A negative grace cut every call at once; one past ~292 years wrapped the clock.
  EXPECT_EQ(Parse({"--shutdown-grace-ms", "-1"}).exit_code, 2);
  EXPECT_EQ(Parse({"--shutdown-grace-ms", "9223372036854775807"}).exit_code, 2);
  EXPECT_EQ(Parse({"--shutdown-grace-ms", "0"}).exit_code, 0);
  EXPECT_NE(Parse({"--tls-cert", "a.pem"}).exit_code, 0) << "cert without key";
  EXPECT_NE(Parse({"--max-queue-size", "2", "--max-batch-size", "4"}).exit_code, 0);
  // CLI11's NonNegativeNumber lets NaN through; every answer's energy would be NaN.
  EXPECT_NE(Parse({"--power-watts-per-core", "nan"}).exit_code, 0);
  EXPECT_NE(Parse({"--power-idle-watts", "inf"}).exit_code, 0);
  EXPECT_EQ(Parse({"--power-idle-watts", "3.5"}).exit_code, 0);
  EXPECT_FALSE(Parse({"--max-batch-size", "0"}).config.has_value());
}

TEST(ServerConfig, HelpExitsZeroAndListsEnvironment) {
  ::testing::internal::CaptureStdout();
  ParseResult r = Parse({"--help"});
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_FALSE(r.config.has_value());
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(out, HasSubstr("--max-queue-delay-us"));
  EXPECT_THAT(out, HasSubstr("POTAMOI_MAX_QUEUE_DELAY_US"));
  EXPECT_THAT(out, HasSubstr("--keepalive-time-ms"));
  EXPECT_THAT(out, HasSubstr("--tls-client-ca"));
  EXPECT_THAT(out, HasSubstr("Precedence"));
  // Booleans name their default (CLI11's "{false}" beside them is what --no-warmup sets).
  EXPECT_THAT(out, HasSubstr("before reporting SERVING (default: on)"));
}

TEST(ServerConfig, ReadsTokenFile) {
  const std::string file = WriteFile("token", "  s3cret\n");
  ParseResult r = Parse({"--auth-token-file", file});
  ASSERT_TRUE(r.config.has_value());
  EXPECT_EQ(r.config->auth_token, "s3cret");
  EXPECT_THAT(Describe(*r.config), ::testing::Not(HasSubstr("s3cret")));
  EXPECT_NE(Parse({"--auth-token-file", "/nonexistent/token"}).exit_code, 0);
}

TEST(ServerConfig, RefusesATokenAndATokenFileTogether) {
  const std::string file = WriteFile("token", "from-file\n");
  ParseResult r = Parse({"--auth-token", "on-the-line", "--auth-token-file", file});
  EXPECT_FALSE(r.config.has_value());
  EXPECT_EQ(r.exit_code, 2);
}

// A directory opens as a file and reads as empty: TLS material would reach gRPC as an
// empty PEM. The error names the flag and says what the path is.
TEST(ServerConfig, ReadTextFileRefusesADirectoryAndNamesTheFlag) {
  const std::string dir = ::testing::TempDir();
  absl::StatusOr<std::string> text = ReadTextFile(dir, "--tls-cert");
  EXPECT_EQ(text.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(text.status().message(), HasSubstr("--tls-cert: "));
  EXPECT_THAT(text.status().message(), HasSubstr("is a directory"));
  text = ReadTextFile("/nonexistent/cert.pem", "--tls-cert");
  EXPECT_EQ(text.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(text.status().message(), HasSubstr("/nonexistent/cert.pem"));
  EXPECT_EQ(*ReadTextFile(WriteFile("pem", "-----BEGIN x"), "--tls-cert"), "-----BEGIN x");
}

TEST(Logging, JsonLinesCarryRequestIds) {
  const std::string line =
      FormatJsonLogLine("warning", "rid=g-7 frame \"3\" failed\n", 1'700'000'000'123'000, 42);
  EXPECT_EQ(line,
            "{\"ts\":\"2023-11-14T22:13:20.123Z\",\"level\":\"warning\",\"thread\":42,"
            "\"request_id\":\"g-7\",\"msg\":\"frame \\\"3\\\" failed\\n\"}\n");
  EXPECT_THAT(FormatJsonLogLine("info", "plain", 0, 1), HasSubstr("\"msg\":\"plain\""));
  EXPECT_TRUE(SetupLogging("json", "debug").ok());
  EXPECT_FALSE(SetupLogging("xml", "info").ok());
  EXPECT_FALSE(SetupLogging("text", "loud").ok());
}

}  // namespace
}  // namespace potamoi::server
