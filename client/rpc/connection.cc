#include "client/rpc/connection.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "client/internal/status_macros.h"
#include "data/file_io.h"

namespace potamoi::client::rpc {
namespace {

absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> MakeCredentials(
    const ConnectionOptions& o) {
  if (!o.tls) {
    if (!o.ca_path.empty() || !o.cert_path.empty() || !o.key_path.empty() ||
        !o.tls_server_name.empty()) {
      return absl::InvalidArgumentError("--ca, --cert, --key and --tls-server-name need --tls");
    }
    return grpc::InsecureChannelCredentials();
  }
  if (o.cert_path.empty() != o.key_path.empty()) {
    return absl::InvalidArgumentError("--cert and --key must be given together");
  }
  grpc::SslCredentialsOptions ssl;
  if (!o.ca_path.empty()) {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(ssl.pem_root_certs, data::ReadFile(o.ca_path));
  }
  if (!o.cert_path.empty()) {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(ssl.pem_cert_chain, data::ReadFile(o.cert_path));
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(ssl.pem_private_key, data::ReadFile(o.key_path));
  }
  return grpc::SslCredentials(ssl);
}

// The bearer token: --token, or the one line of --token-file (kept out of `ps` and shell
// history). Every problem with the file is a usage error.
absl::StatusOr<std::string> ResolveToken(const ConnectionOptions& o) {
  if (o.token_file.empty()) {
    POTAMOI_CLIENT_RETURN_IF_ERROR(data::CheckTokenText(o.token, "--token"));
    return o.token;
  }
  if (!o.token.empty()) return absl::InvalidArgumentError("give --token or --token-file, not both");
  absl::StatusOr<std::string> token = data::ReadTokenFile(o.token_file, "--token-file");
  if (!token.ok()) return absl::InvalidArgumentError(token.status().message());
  return token;
}

// Runs `call(stub, ctx)` until it returns something other than UNAVAILABLE, the attempts
// run out, or the next backoff would pass the deadline.
template <typename Call>
grpc::Status WithRetries(Connection& c, int* attempts_out, Call call) {
  const ConnectionOptions& o = c.options();
  const int max_attempts = std::max(1, o.retry.max_attempts);
  const bool has_deadline = o.deadline_ms > 0;
  const auto deadline = std::chrono::system_clock::now() + std::chrono::milliseconds(o.deadline_ms);
  grpc::Status status;
  int attempt = 0;
  // One pick of the shared round-robin per call, then the next targets in turn: other
  // threads advancing the counter must not send a retry back to the target that failed.
  size_t first = 0;
  c.NextStub(&first);
  while (true) {
    ++attempt;
    grpc::ClientContext ctx;
    if (has_deadline) {
      c.ConfigureContext(&ctx, deadline);
    } else {
      c.ConfigureContext(&ctx);
    }
    status = call(c.stub((first + attempt - 1) % c.num_targets()), &ctx);
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE || attempt >= max_attempts) break;
    const auto delay = RandomBackoffDelay(o.retry, attempt);
    if (has_deadline && std::chrono::system_clock::now() + delay >= deadline) break;
    std::this_thread::sleep_for(delay);
  }
  if (attempts_out != nullptr) *attempts_out = attempt;
  return status;
}

}  // namespace

std::chrono::milliseconds BackoffDelay(const RetryOptions& o, int retry, double unit_random) {
  double ms = o.initial_backoff_ms * std::pow(o.multiplier, std::max(0, retry - 1));
  ms = std::min(ms, static_cast<double>(o.max_backoff_ms));
  ms *= 1.0 + o.jitter * (2.0 * unit_random - 1.0);
  return std::chrono::milliseconds(static_cast<int64_t>(std::max(0.0, std::round(ms))));
}

std::chrono::milliseconds RandomBackoffDelay(const RetryOptions& o, int retry) {
  thread_local std::mt19937_64 rng(std::random_device{}());
  return BackoffDelay(o, retry, std::uniform_real_distribution<double>(0.0, 1.0)(rng));
}

absl::StatusOr<std::unique_ptr<Connection>> Connection::Create(const ConnectionOptions& options) {
  if (options.targets.empty()) return absl::InvalidArgumentError("no --target given");
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ChannelCredentials> creds,
                                  MakeCredentials(options));
  ConnectionOptions resolved = options;
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(resolved.token, ResolveToken(options));
  std::unique_ptr<Connection> c(new Connection(resolved));
  for (const std::string& target : options.targets) {
    if (target.empty()) return absl::InvalidArgumentError("empty --target");
    grpc::ChannelArguments args;
    // Spreads calls over every address a DNS name resolves to (and is harmless for one).
    args.SetLoadBalancingPolicyName("round_robin");
    args.SetMaxReceiveMessageSize(options.max_message_bytes);
    args.SetMaxSendMessageSize(options.max_message_bytes);
    // Retries are ours (counted, bounded); keep gRPC's transparent ones out of the way.
    args.SetInt(GRPC_ARG_ENABLE_RETRIES, 0);
    // gRPC backs reconnects off up to 120 s; a client waiting for a (re)starting daemon
    // should see it within a couple of seconds.
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
    if (!options.tls_server_name.empty()) {
      args.SetSslTargetNameOverride(options.tls_server_name);
    }
    c->channels_.push_back(grpc::CreateCustomChannel(target, creds, args));
    c->stubs_.push_back(v1::Grounding::NewStub(c->channels_.back()));
  }
  return c;
}

v1::Grounding::Stub* Connection::NextStub(size_t* index) {
  const size_t i = next_.fetch_add(1, std::memory_order_relaxed) % stubs_.size();
  if (index != nullptr) *index = i;
  return stubs_[i].get();
}

void Connection::ConfigureContext(grpc::ClientContext* ctx) const {
  if (options_.deadline_ms > 0) {
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::milliseconds(options_.deadline_ms));
  }
  if (!options_.token.empty()) ctx->AddMetadata("authorization", "Bearer " + options_.token);
}

void Connection::ConfigureContext(grpc::ClientContext* ctx,
                                  std::chrono::system_clock::time_point deadline) const {
  ctx->set_deadline(deadline);
  if (!options_.token.empty()) ctx->AddMetadata("authorization", "Bearer " + options_.token);
}

grpc::Status Connection::Ground(const v1::GroundRequest& request, v1::GroundResponse* response,
                                int* attempts) {
  return WithRetries(*this, attempts, [&](v1::Grounding::Stub* stub, grpc::ClientContext* ctx) {
    response->Clear();
    return stub->Ground(ctx, request, response);
  });
}

grpc::Status Connection::GetModelInfo(v1::ModelInfo* info, int* attempts) {
  return WithRetries(*this, attempts, [&](v1::Grounding::Stub* stub, grpc::ClientContext* ctx) {
    info->Clear();
    return stub->GetModelInfo(ctx, v1::GetModelInfoRequest(), info);
  });
}

bool Connection::WaitForReady(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::system_clock::now() + timeout;
  bool ok = true;
  for (auto& ch : channels_) ok = ch->WaitForConnected(deadline) && ok;
  return ok;
}

absl::Status Connection::WaitUntilServing(std::chrono::milliseconds timeout) {
  using Clock = std::chrono::system_clock;
  const auto deadline = Clock::now() + timeout;
  // A poll never waits longer than this, so a server that accepts but stalls is polled
  // again, and the wait ends close to `deadline`.
  constexpr auto kPollTimeout = std::chrono::seconds(1);
  constexpr auto kPollInterval = std::chrono::milliseconds(100);
  for (size_t i = 0; i < stubs_.size(); ++i) {
    while (true) {
      grpc::ClientContext ctx;
      ConfigureContext(&ctx, std::min(deadline, Clock::now() + kPollTimeout));
      // Queue the poll until the channel connects instead of failing at once while the
      // server is not listening yet.
      ctx.set_wait_for_ready(true);
      v1::ModelInfo info;
      const grpc::Status s = stubs_[i]->GetModelInfo(&ctx, v1::GetModelInfoRequest(), &info);
      if (s.ok()) break;
      const grpc::StatusCode code = s.error_code();
      if (code != grpc::StatusCode::UNAVAILABLE && code != grpc::StatusCode::FAILED_PRECONDITION &&
          code != grpc::StatusCode::DEADLINE_EXCEEDED) {
        return absl::Status(static_cast<absl::StatusCode>(code),
                            absl::StrCat(options_.targets[i], ": ", s.error_message()));
      }
      const auto now = Clock::now();
      if (now >= deadline) {
        return absl::UnavailableError(absl::StrCat(
            options_.targets[i], " not serving within ", timeout.count(), " ms (last answer ",
            absl::StatusCodeToString(static_cast<absl::StatusCode>(code)), ": ", s.error_message(),
            ")"));
      }
      std::this_thread::sleep_for(std::min<Clock::duration>(kPollInterval, deadline - now));
    }
  }
  return absl::OkStatus();
}

}  // namespace potamoi::client::rpc
