// potamoi-client: global connection flags, then one subcommand from the command table.
//
//   potamoi-client [--target HOST:PORT ...] [--tls --ca ca.pem] [--token T] [--wait-ready-ms MS]
//                  <command> ...
//
// Exit status: 0 on success, 1 when the command fails (the status is printed to stderr),
// 2 on a usage error.
#include <iostream>
#include <memory>
#include <vector>

#include "CLI/CLI.hpp"
#include "client/commands/command.h"

namespace {

void AddGlobalFlags(CLI::App& app, potamoi::client::GlobalOptions* g) {
  auto& c = g->connection;
  app.add_option("--target,-t", c.targets,
                 "server address, repeatable (round-robin); also dns:///host:port")
      ->capture_default_str();
  app.add_flag("--tls", c.tls, "use TLS");
  app.add_option("--ca", c.ca_path, "PEM root certificates (with --tls)");
  app.add_option("--cert", c.cert_path, "PEM client certificate (mutual TLS, with --key)");
  app.add_option("--key", c.key_path, "PEM client private key");
  app.add_option("--tls-server-name", c.tls_server_name, "name to check the certificate against");
  app.add_option("--token", c.token,
                 "bearer token, sent as 'authorization: Bearer <token>' (visible in ps; "
                 "prefer --token-file)");
  app.add_option("--token-file", c.token_file, "read the bearer token from this file")
      ->envname("POTAMOI_CLIENT_TOKEN_FILE");
  app.add_option("--deadline-ms", c.deadline_ms, "deadline per call, retries included; 0 = none")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--retries", c.retry.max_attempts,
                 "attempts per call on UNAVAILABLE (1 = no retry)")
      ->check(CLI::Range(1, 20))
      ->capture_default_str();
  app.add_option("--backoff-ms", c.retry.initial_backoff_ms, "first retry delay")
      ->check(CLI::Range(1, 60000))
      ->capture_default_str();
  app.add_option("--max-backoff-ms", c.retry.max_backoff_ms, "retry delay cap")
      ->check(CLI::Range(1, 600000))
      ->capture_default_str();
  app.add_option("--wait-ready-ms", g->wait_ready_ms,
                 "first wait up to this long until every target serves the model (the daemon "
                 "answers FAILED_PRECONDITION while it loads); 0 = do not wait")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--verbose,-v", g->verbose, "diagnostics on stderr");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"potamoi-client: ground, stream, bench and eval against a Potamoi server"};
  app.require_subcommand(1);
  potamoi::client::GlobalOptions global;
  AddGlobalFlags(app, &global);

  std::vector<std::unique_ptr<potamoi::client::Command>> commands;
  commands.push_back(potamoi::client::MakeGroundCommand());
  commands.push_back(potamoi::client::MakeStreamCommand());
  commands.push_back(potamoi::client::MakeBenchCommand());
  commands.push_back(potamoi::client::MakeEvalCommand());
  commands.push_back(potamoi::client::MakeInfoCommand());
  std::vector<std::pair<CLI::App*, potamoi::client::Command*>> table;
  for (auto& c : commands) table.emplace_back(c->Register(app), c.get());

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  for (auto& [sub, command] : table) {
    if (!sub->parsed()) continue;
    absl::Status s;
    try {
      s = command->Run(global);
    } catch (const std::exception& e) {
      s = absl::InternalError(std::string("unexpected exception: ") + e.what());
    }
    if (!s.ok()) {
      if (potamoi::client::IsUsageError(s)) {
        std::cerr << "potamoi-client " << sub->get_name() << ": " << s.message()
                  << "\nRun with --help for more information.\n";
        return 2;
      }
      std::cerr << "potamoi-client " << sub->get_name() << ": " << s << "\n";
      return 1;
    }
    return 0;
  }
  return 2;
}
