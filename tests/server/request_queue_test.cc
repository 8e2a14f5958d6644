#include "server/batcher/request_queue.h"

#include <memory>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace potamoi::server::batcher {
namespace {

class R : public Request {
 public:
  R(uint64_t id, Priority p) : Request(id, p, absl::InfiniteFuture()) {}
  void Reject(const absl::Status&) override {}
};

const absl::Time t0 = absl::FromUnixSeconds(100);

void Push(RequestQueue& q, uint64_t id, Priority p, absl::Duration at) {
  q.Push(std::make_unique<R>(id, p), t0 + at);
}

std::vector<uint64_t> Drain(RequestQueue& q) {
  std::vector<uint64_t> ids;
  while (auto r = q.PopNext()) ids.push_back(r->id());
  return ids;
}

TEST(RequestQueue, FifoWithinALane) {
  RequestQueue q(absl::Milliseconds(50));
  for (uint64_t i = 1; i <= 3; ++i) Push(q, i, Priority::kBulk, absl::Milliseconds(i));
  EXPECT_THAT(Drain(q), ::testing::ElementsAre(1, 2, 3));
}

TEST(RequestQueue, StreamBoostOrdersLanes) {
  RequestQueue q(absl::Milliseconds(10));
  Push(q, 1, Priority::kBulk, absl::Milliseconds(0));
  Push(q, 2, Priority::kStream, absl::Milliseconds(5));   // rank -5: first
  Push(q, 3, Priority::kStream, absl::Milliseconds(15));  // rank 5: after bulk 1
  Push(q, 4, Priority::kBulk, absl::Milliseconds(6));     // rank 6
  EXPECT_THAT(Drain(q), ::testing::ElementsAre(2, 1, 3, 4));
}

TEST(RequestQueue, RemoveAndOldestArrival) {
  RequestQueue q(absl::ZeroDuration());
  EXPECT_FALSE(q.OldestArrival().has_value());
  Push(q, 1, Priority::kBulk, absl::Milliseconds(3));
  Push(q, 2, Priority::kStream, absl::Milliseconds(1));
  EXPECT_EQ(q.OldestArrival(), t0 + absl::Milliseconds(1));
  EXPECT_EQ(q.Remove(2)->id(), 2u);
  EXPECT_EQ(q.Remove(2), nullptr);
  EXPECT_EQ(q.OldestArrival(), t0 + absl::Milliseconds(3));
  EXPECT_EQ(q.size(), 1u);
  auto removed = q.RemoveIf([](const Request& r) { return r.id() == 1; });
  ASSERT_EQ(removed.size(), 1u);
  EXPECT_TRUE(q.empty());
}

}  // namespace
}  // namespace potamoi::server::batcher
