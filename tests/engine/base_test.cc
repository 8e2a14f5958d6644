#include <atomic>
#include <numeric>
#include <vector>

#include "engine/base/check.h"
#include "engine/base/status_macros.h"
#include "engine/base/thread_pool.h"
#include "engine/tensor/arena.h"
#include "engine/tensor/tensor.h"
#include "gtest/gtest.h"

namespace potamoi::engine {
namespace {

absl::StatusOr<int> Half(int x) {
  if (x % 2) return absl::InvalidArgumentError("odd");
  return x / 2;
}

absl::Status Quarter(int x, int* out) {
  POTAMOI_ASSIGN_OR_RETURN(int h, Half(x));
  POTAMOI_ASSIGN_OR_RETURN(*out, Half(h));
  POTAMOI_RETURN_IF_ERROR(absl::OkStatus());
  return absl::OkStatus();
}

TEST(StatusMacros, PropagateErrorsAndAssignValues) {
  int out = 0;
  EXPECT_TRUE(Quarter(8, &out).ok());
  EXPECT_EQ(out, 2);
  EXPECT_EQ(Quarter(6, &out).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Quarter(7, &out).code(), absl::StatusCode::kInvalidArgument);
}

TEST(CheckDeathTest, CheckAbortsWithTheCondition) {
  EXPECT_DEATH(POTAMOI_CHECK(1 + 1 == 3), "1 \\+ 1 == 3");
}

TEST(ThreadPool, ParallelForVisitsEveryIndexOnce) {
  for (int threads : {1, 2, 3, 8}) {
    ThreadPool pool(threads);
    for (int64_t n : {0, 1, 2, 7, 13, 127, 1000}) {
      std::vector<std::atomic<int>> hits(n);
      pool.ParallelFor(n, [&](int64_t i) { hits[i].fetch_add(1); });
      for (int64_t i = 0; i < n; ++i)
        EXPECT_EQ(hits[i].load(), 1) << "threads " << threads << " n " << n << " i " << i;
    }
  }
}

TEST(ThreadPool, RangesAreStaticAndWorkersDistinct) {
  ThreadPool pool(4);
  std::vector<int> owner(10, -1);
  pool.ParallelForRange(10, [&](int64_t b, int64_t e, int w) {
    for (int64_t i = b; i < e; ++i) owner[i] = w;
  });
  // 10 over 4 parts: sizes 3, 3, 2, 2 in worker order.
  EXPECT_EQ(owner, (std::vector<int>{0, 0, 0, 1, 1, 1, 2, 2, 3, 3}));
}

TEST(ThreadPool, NestedCallsRunInline) {
  ThreadPool pool(3);
  std::atomic<int> total{0};
  pool.ParallelFor(6, [&](int64_t) { pool.ParallelFor(5, [&](int64_t) { total.fetch_add(1); }); });
  EXPECT_EQ(total.load(), 30);
}

TEST(ThreadPool, ManySmallJobs) {
  ThreadPool pool(2);
  int64_t sum = 0;
  for (int r = 0; r < 2000; ++r) {
    std::vector<int64_t> part(2, 0);
    pool.ParallelForRange(100, [&](int64_t b, int64_t e, int w) {
      for (int64_t i = b; i < e; ++i) part[w] += i;
    });
    sum += part[0] + part[1];
  }
  EXPECT_EQ(sum, 2000 * 4950);
}

TEST(Arena, AlignedAndLifo) {
  Arena arena(1024);
  float* a = arena.AllocFloats(3);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(a) % Arena::kAlignment, 0u);
  auto mark = arena.Mark();
  float* b = arena.AllocFloats(5);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(b) % Arena::kAlignment, 0u);
  arena.Rewind(mark);
  EXPECT_EQ(arena.AllocFloats(5), b);
}

TEST(Arena, ConsolidatesAfterFirstPassAndThenStopsAllocating) {
  Arena arena;
  auto pass = [&] {
    arena.Reset();
    std::vector<float*> ptrs;
    for (int i = 0; i < 20; ++i) {
      float* p = arena.AllocFloats(100000 + 1000 * i);
      p[0] = 1;
      p[100000 + 1000 * i - 1] = 2;  // the whole range is writable
      ptrs.push_back(p);
    }
    {
      ArenaScope scope(arena);
      arena.AllocFloats(1 << 20);
    }
  };
  pass();
  const uint64_t after_first = arena.heap_allocations();
  EXPECT_GT(after_first, 1u);
  pass();
  const uint64_t after_second = arena.heap_allocations();
  pass();
  pass();
  EXPECT_EQ(arena.heap_allocations(), after_second);
  EXPECT_GE(arena.capacity_bytes(), arena.high_water_bytes());
}

TEST(Tensor, ShapeAndViews) {
  Arena arena;
  Tensor t = Tensor::Alloc(arena, {2, 3, 4, 5});
  EXPECT_EQ(t.numel(), 120);
  EXPECT_EQ(t.plane(), 20);
  EXPECT_EQ(t.Sample(1).data(), t.data() + 60);
  EXPECT_EQ(t.Sample(1).shape(), (Shape{1, 3, 4, 5}));
  EXPECT_EQ(t.Reshaped({2, 60}).shape().ToString(), "[2, 60]");
}

}  // namespace
}  // namespace potamoi::engine
