#include <thread>
#include <vector>

#include "engine/cache/prompt_cache.h"
#include "gtest/gtest.h"

namespace potamoi::engine {
namespace {

std::shared_ptr<const TextFeatures> Features(float v) {
  auto f = std::make_shared<TextFeatures>();
  f->token_ids = {2};
  f->n_embd = 2;
  f->data = {v, v};
  return f;
}

TEST(PromptCache, CountsHitsAndMisses) {
  PromptCache cache(4);
  EXPECT_EQ(cache.Lookup("a"), nullptr);
  cache.Insert("a", Features(1));
  auto hit = cache.Lookup("a");
  ASSERT_NE(hit, nullptr);
  EXPECT_EQ(hit->data[0], 1);
  const auto c = cache.counters();
  EXPECT_EQ(c.hits, 1u);
  EXPECT_EQ(c.misses, 1u);
  EXPECT_EQ(c.entries, 1u);
}

TEST(PromptCache, EvictsLeastRecentlyUsed) {
  PromptCache cache(2);
  cache.Insert("a", Features(1));
  cache.Insert("b", Features(2));
  ASSERT_NE(cache.Lookup("a"), nullptr);  // b is now the least recently used
  cache.Insert("c", Features(3));
  EXPECT_NE(cache.Lookup("a"), nullptr);
  EXPECT_EQ(cache.Lookup("b"), nullptr);
  EXPECT_NE(cache.Lookup("c"), nullptr);
  EXPECT_EQ(cache.counters().entries, 2u);
}

TEST(PromptCache, ReplacesExistingKey) {
  PromptCache cache(2);
  cache.Insert("a", Features(1));
  cache.Insert("a", Features(5));
  EXPECT_EQ(cache.Lookup("a")->data[0], 5);
  EXPECT_EQ(cache.counters().entries, 1u);
}

TEST(PromptCache, EvictedValueStaysAliveForHolder) {
  PromptCache cache(1);
  cache.Insert("a", Features(1));
  auto held = cache.Lookup("a");
  cache.Insert("b", Features(2));
  EXPECT_EQ(cache.Lookup("a"), nullptr);
  EXPECT_EQ(held->data[1], 1);
}

TEST(PromptCache, ZeroCapacityDisables) {
  PromptCache cache(0);
  cache.Insert("a", Features(1));
  EXPECT_EQ(cache.Lookup("a"), nullptr);
  EXPECT_EQ(cache.counters().misses, 1u);
  EXPECT_EQ(cache.counters().entries, 0u);
}

TEST(PromptCache, ConcurrentUseKeepsCountsConsistent) {
  PromptCache cache(8);
  constexpr int kThreads = 4, kOps = 2000;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&cache, t] {
      for (int i = 0; i < kOps; ++i) {
        std::string key = std::to_string((i * 7 + t) % 16);
        key.insert(0, 1, 'k');
        if (cache.Lookup(key) == nullptr) cache.Insert(key, Features(static_cast<float>(i)));
      }
    });
  }
  for (auto& th : threads) th.join();
  const auto c = cache.counters();
  EXPECT_EQ(c.hits + c.misses, uint64_t{kThreads} * kOps);
  EXPECT_LE(c.entries, 8u);
}

}  // namespace
}  // namespace potamoi::engine
