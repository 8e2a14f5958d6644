// HTTP endpoint for scrapes, on civetweb. Mirrors prometheus-cpp's Exposer
// (RegisterCollectable with a weak_ptr and a URI) but is created through a factory that
// returns a status instead of throwing.
//
//   auto exposer = Exposer::Create("127.0.0.1:9464");      // "127.0.0.1:0": any free port
//   (*exposer)->RegisterCollectable(metrics);              // shared_ptr<Collectable>
//   int port = (*exposer)->GetListeningPorts().at(0);
//
// Each GET of a registered URI collects every live collectable registered on it (expired
// weak_ptrs are skipped) and answers 200 with the text format (text_serializer.h); any
// other method answers 405. Thread-safety: all methods are thread-safe; requests are
// served on civetweb's own threads.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/metrics/registry.h"

struct mg_context;
struct mg_connection;

namespace potamoi::server::metrics {

class Exposer {
 public:
  // `bind_address` is civetweb's listening_ports syntax: "host:port" (IPv6 as
  // "[::1]:port"); port 0 picks a free port. Unavailable when the address cannot be bound.
  // Each worker thread holds one connection until its request is read (at most 2 s), so
  // the pool must outnumber idle or slow clients: with 2, two idle connections held off
  // every scrape and the healthcheck for 10 s.
  static absl::StatusOr<std::unique_ptr<Exposer>> Create(const std::string& bind_address,
                                                         int num_threads = 16);
  ~Exposer();  // stops the server and waits for running handlers
  Exposer(const Exposer&) = delete;
  Exposer& operator=(const Exposer&) = delete;

  void RegisterCollectable(const std::weak_ptr<Collectable>& collectable,
                           const std::string& uri = "/metrics");
  // The bound ports, in listening order.
  std::vector<int> GetListeningPorts() const;

 private:
  Exposer() = default;
  static int Handle(mg_connection* conn, void* self);
  int Serve(mg_connection* conn, const std::string& uri);

  mg_context* ctx_ = nullptr;
  std::string bind_address_;
  mutable absl::Mutex mu_;
  std::map<std::string, std::vector<std::weak_ptr<Collectable>>> collectables_ ABSL_GUARDED_BY(mu_);
};

// Where shutdown connects to wake civetweb's accept loop, one address per entry of
// `bind_address` (comma-separated civetweb syntax) paired with the bound `ports` in order:
// the entry's own host, or its family's loopback when it listens on every interface
// ("9464", "0.0.0.0:9464", "[::]:9464", "+9464"). Numeric hosts only, as civetweb's.
struct KnockTarget {
  std::string host;  // numeric, without brackets
  int port = 0;
};
std::vector<KnockTarget> ShutdownKnockTargets(const std::string& bind_address,
                                              const std::vector<int>& ports);

}  // namespace potamoi::server::metrics
