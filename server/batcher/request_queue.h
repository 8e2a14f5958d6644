// The batcher's waiting room: two FIFO lanes (stream frames, bulk calls) merged by an
// aging rule. A request's rank is its arrival time, minus `stream_boost` for stream
// frames; PopNext() takes the lowest rank. Within a lane arrival order is FIFO, so only
// the two lane heads compete, and a bulk request that has waited `stream_boost` longer
// than the newest stream frame goes first: streams are favoured, bulk is never starved.
//
// Not thread-safe: the DynamicBatcher guards it with its own mutex.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "absl/time/time.h"
#include "server/batcher/request.h"

namespace potamoi::server::batcher {

class RequestQueue {
 public:
  explicit RequestQueue(absl::Duration stream_boost) : stream_boost_(stream_boost) {}

  // Takes ownership and stamps the request's arrival(), which must not be earlier than
  // that of any request pushed before it in the same lane.
  void Push(std::unique_ptr<Request> request, absl::Time arrival);

  // The next request in priority order, or nullptr when empty.
  std::unique_ptr<Request> PopNext();

  // Removes and returns the request with this id, or nullptr if it is not queued.
  std::unique_ptr<Request> Remove(uint64_t id);

  // Removes and returns every request for which `pred` is true, in queue order.
  std::vector<std::unique_ptr<Request>> RemoveIf(const std::function<bool(const Request&)>& pred);

  // Calls `fn` on every queued request (any order).
  void ForEach(const std::function<void(const Request&)>& fn) const;

  // The earliest arrival over both lanes; nullopt when empty.
  std::optional<absl::Time> OldestArrival() const;

  size_t size() const { return stream_.size() + bulk_.size(); }
  size_t size(Priority priority) const {
    return priority == Priority::kStream ? stream_.size() : bulk_.size();
  }
  bool empty() const { return size() == 0; }

 private:
  using Lane = std::deque<std::unique_ptr<Request>>;
  Lane& lane(Priority p) { return p == Priority::kStream ? stream_ : bulk_; }

  absl::Duration stream_boost_;
  Lane stream_;
  Lane bulk_;
};

}  // namespace potamoi::server::batcher
