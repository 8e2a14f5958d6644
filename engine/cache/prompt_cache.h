// A thread-safe LRU cache of text-encoder outputs, keyed by the normalised prompt text.
//
// The text encoder output of a prompt depends only on its token ids, and the ids only on
// the normalised text (for a fixed model), so every Engine built on one Model shares one
// cache (see engine/api/engine.cc). Values are immutable and reference-counted: an entry
// evicted while an Engine still uses it stays alive until that Engine drops it.
//
//   PromptCache cache(256);
//   if (auto hit = cache.Lookup(key)) { ... hit->data ... }
//   else cache.Insert(key, std::make_shared<const TextFeatures>(...));
//
// Capacity 0 disables the cache: Lookup always misses (and counts the miss), Insert does
// nothing. All methods are thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <list>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"

namespace potamoi::engine {

// One prompt's text features.
struct TextFeatures {
  int n_embd = 0;
  std::vector<int32_t> token_ids;  // what they were encoded from
  std::vector<float> data;         // [token_ids.size(), n_embd], row-major
  int n_tokens() const { return static_cast<int>(token_ids.size()); }
};

struct PromptCacheCounters {
  uint64_t hits = 0, misses = 0;
  size_t entries = 0;
};

class PromptCache {
 public:
  explicit PromptCache(size_t capacity);
  PromptCache(const PromptCache&) = delete;
  PromptCache& operator=(const PromptCache&) = delete;

  // The cached features for `key` (moved to most recently used) and a hit, or nullptr
  // and a miss.
  std::shared_ptr<const TextFeatures> Lookup(std::string_view key);
  // Inserts or replaces `key`, evicting the least recently used entry when full. Not
  // counted as a hit or miss.
  void Insert(std::string_view key, std::shared_ptr<const TextFeatures> value);
  void Clear();

  PromptCacheCounters counters() const;
  size_t capacity() const { return capacity_; }

 private:
  struct Entry {
    std::string key;
    std::shared_ptr<const TextFeatures> value;
  };
  using List = std::list<Entry>;

  const size_t capacity_;
  mutable absl::Mutex mu_;
  List lru_ ABSL_GUARDED_BY(mu_);  // most recently used first
  absl::flat_hash_map<std::string, List::iterator> index_ ABSL_GUARDED_BY(mu_);
  uint64_t hits_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t misses_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace potamoi::engine
