#include "server/metrics/exposer.h"

#include <civetweb.h>
#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "server/metrics/text_serializer.h"

namespace potamoi::server::metrics {
namespace {

// civetweb wants one mg_init_library per process before mg_start.
void InitCivetweb() {
  static std::once_flag once;
  std::call_once(once, [] { mg_init_library(0); });
}

void Reply(mg_connection* conn, int code, const char* reason, const std::string& body,
           const char* content_type, bool head_only = false) {
  mg_printf(conn,
            "HTTP/1.1 %d %s\r\nContent-Type: %s\r\nContent-Length: %zu\r\n"
            "Connection: close\r\n\r\n",
            code, reason, content_type, body.size());
  if (!head_only) mg_write(conn, body.data(), body.size());
}

// A knock target as a socket address, resolved once before the knock loop.
struct KnockAddress {
  sockaddr_storage address;
  socklen_t length;
};

std::vector<KnockAddress> ResolveKnockTargets(const std::vector<KnockTarget>& targets) {
  std::vector<KnockAddress> resolved;
  addrinfo hints{};
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICHOST | AI_NUMERICSERV;
  for (const KnockTarget& target : targets) {
    addrinfo* found = nullptr;
    const std::string port = std::to_string(target.port);
    if (getaddrinfo(target.host.c_str(), port.c_str(), &hints, &found) != 0) continue;
    for (const addrinfo* a = found; a != nullptr; a = a->ai_next) {
      KnockAddress knock{};
      std::memcpy(&knock.address, a->ai_addr, a->ai_addrlen);
      knock.length = a->ai_addrlen;
      resolved.push_back(knock);
    }
    freeaddrinfo(found);
  }
  return resolved;
}

// One connect, result ignored: the accept is what wakes civetweb's loop.
void Knock(const KnockAddress& knock) {
  const int fd = socket(knock.address.ss_family, SOCK_STREAM, 0);
  if (fd < 0) return;
  connect(fd, reinterpret_cast<const sockaddr*>(&knock.address), knock.length);
  close(fd);
}

}  // namespace

std::vector<KnockTarget> ShutdownKnockTargets(const std::string& bind_address,
                                              const std::vector<int>& ports) {
  std::vector<KnockTarget> targets;
  size_t index = 0;
  for (absl::string_view entry : absl::StrSplit(bind_address, ',', absl::SkipWhitespace())) {
    if (index >= ports.size()) break;
    const int port = ports[index++];
    entry = absl::StripAsciiWhitespace(entry);
    if (absl::ConsumePrefix(&entry, "+")) {  // IPv4 and IPv6 on every interface
      targets.push_back({"127.0.0.1", port});
      continue;
    }
    std::string host = "127.0.0.1";
    if (absl::ConsumePrefix(&entry, "[")) {
      const size_t end = entry.find(']');
      host = std::string(entry.substr(0, end));
      if (host.empty() || host == "::") host = "::1";
    } else if (const size_t colon = entry.rfind(':'); colon != absl::string_view::npos) {
      host = std::string(entry.substr(0, colon));
      if (host.empty() || host == "0.0.0.0") host = "127.0.0.1";
    }
    targets.push_back({std::move(host), port});
  }
  return targets;
}

absl::StatusOr<std::unique_ptr<Exposer>> Exposer::Create(const std::string& bind_address,
                                                         int num_threads) {
  InitCivetweb();
  const std::string threads = std::to_string(num_threads < 1 ? 1 : num_threads);
  const char* options[] = {"listening_ports",
                           bind_address.c_str(),
                           "num_threads",
                           threads.c_str(),
                           "request_timeout_ms",
                           "2000",
                           nullptr};
  std::unique_ptr<Exposer> exposer(new Exposer());
  exposer->bind_address_ = bind_address;
  mg_callbacks callbacks;
  std::memset(&callbacks, 0, sizeof(callbacks));
  exposer->ctx_ = mg_start(&callbacks, exposer.get(), options);
  if (exposer->ctx_ == nullptr) {
    constexpr unsigned kIpv6Feature = 8;  // mg_check_feature's bit for IPv6
    const bool ipv6 = bind_address.find('[') != std::string::npos;
    return absl::UnavailableError(
        absl::StrCat("metrics: cannot listen on '", bind_address, "' (",
                     ipv6 && mg_check_feature(kIpv6Feature) == 0
                         ? "this civetweb is built without IPv6: use an IPv4 address"
                         : "in use or invalid",
                     ")"));
  }
  return exposer;
}

Exposer::~Exposer() {
  if (ctx_ == nullptr) return;
  // civetweb's accept loop polls with a fixed 2 s timeout and notices the stop flag only
  // then, or on a new connection. Knock on our own addresses until mg_stop returns, so
  // shutdown takes milliseconds instead of up to 2 s.
  const std::vector<KnockAddress> addresses =
      ResolveKnockTargets(ShutdownKnockTargets(bind_address_, GetListeningPorts()));
  std::atomic<bool> stopped{false};
  std::thread knocker([&] {
    while (!stopped.load()) {
      for (const KnockAddress& address : addresses) Knock(address);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  mg_stop(ctx_);
  stopped.store(true);
  knocker.join();
}

void Exposer::RegisterCollectable(const std::weak_ptr<Collectable>& collectable,
                                  const std::string& uri) {
  bool first = false;
  {
    absl::MutexLock lock(&mu_);
    auto& list = collectables_[uri];
    first = list.empty();
    list.push_back(collectable);
  }
  if (first) mg_set_request_handler(ctx_, uri.c_str(), &Exposer::Handle, this);
}

std::vector<int> Exposer::GetListeningPorts() const {
  mg_server_port ports[8];
  const int n = mg_get_server_ports(ctx_, 8, ports);
  std::vector<int> out;
  for (int i = 0; i < n; ++i) out.push_back(ports[i].port);
  return out;
}

int Exposer::Handle(mg_connection* conn, void* self) {
  const mg_request_info* info = mg_get_request_info(conn);
  return static_cast<Exposer*>(self)->Serve(conn, info->local_uri ? info->local_uri : "");
}

int Exposer::Serve(mg_connection* conn, const std::string& uri) {
  const mg_request_info* info = mg_get_request_info(conn);
  if (std::strcmp(info->request_method, "GET") != 0 &&
      std::strcmp(info->request_method, "HEAD") != 0) {
    Reply(conn, 405, "Method Not Allowed", "only GET\n", "text/plain");
    return 405;
  }
  std::vector<std::shared_ptr<Collectable>> live;
  {
    absl::MutexLock lock(&mu_);
    auto it = collectables_.find(uri);
    // civetweb matches handlers by prefix: /metrics/ or /metricsX must not look like an
    // empty but healthy endpoint to a mistyped scrape config.
    if (it == collectables_.end()) {
      Reply(conn, 404, "Not Found", "no such path\n", "text/plain");
      return 404;
    }
    for (const auto& weak : it->second) {
      if (auto c = weak.lock()) live.push_back(std::move(c));
    }
  }
  std::vector<MetricFamily> families;
  for (const auto& c : live) {
    std::vector<MetricFamily> f = c->Collect();
    families.insert(families.end(), std::make_move_iterator(f.begin()),
                    std::make_move_iterator(f.end()));
  }
  Reply(conn, 200, "OK", TextSerializer().Serialize(families), kTextContentType,
        std::strcmp(info->request_method, "HEAD") == 0);
  return 200;
}

}  // namespace potamoi::server::metrics
