#include "server/batcher/request_queue.h"

#include <algorithm>
#include <utility>

namespace potamoi::server::batcher {

void RequestQueue::Push(std::unique_ptr<Request> request, absl::Time arrival) {
  request->arrival_ = arrival;
  Lane& l = lane(request->priority());
  l.push_back(std::move(request));
}

std::unique_ptr<Request> RequestQueue::PopNext() {
  if (empty()) return nullptr;
  Lane* from = nullptr;
  if (bulk_.empty()) {
    from = &stream_;
  } else if (stream_.empty()) {
    from = &bulk_;
  } else {
    // Ties go to the stream lane.
    const absl::Time stream_rank = stream_.front()->arrival() - stream_boost_;
    from = stream_rank <= bulk_.front()->arrival() ? &stream_ : &bulk_;
  }
  std::unique_ptr<Request> out = std::move(from->front());
  from->pop_front();
  return out;
}

std::unique_ptr<Request> RequestQueue::Remove(uint64_t id) {
  for (Lane* l : {&stream_, &bulk_}) {
    auto it = std::find_if(l->begin(), l->end(),
                           [id](const std::unique_ptr<Request>& r) { return r->id() == id; });
    if (it != l->end()) {
      std::unique_ptr<Request> out = std::move(*it);
      l->erase(it);
      return out;
    }
  }
  return nullptr;
}

std::vector<std::unique_ptr<Request>> RequestQueue::RemoveIf(
    const std::function<bool(const Request&)>& pred) {
  std::vector<std::unique_ptr<Request>> out;
  for (Lane* l : {&stream_, &bulk_}) {
    Lane kept;
    for (auto& r : *l) {
      if (pred(*r)) {
        out.push_back(std::move(r));
      } else {
        kept.push_back(std::move(r));
      }
    }
    l->swap(kept);
  }
  return out;
}

void RequestQueue::ForEach(const std::function<void(const Request&)>& fn) const {
  for (const Lane* l : {&stream_, &bulk_}) {
    for (const auto& r : *l) fn(*r);
  }
}

std::optional<absl::Time> RequestQueue::OldestArrival() const {
  if (empty()) return std::nullopt;
  if (stream_.empty()) return bulk_.front()->arrival();
  if (bulk_.empty()) return stream_.front()->arrival();
  return std::min(stream_.front()->arrival(), bulk_.front()->arrival());
}

}  // namespace potamoi::server::batcher
