#include "engine/cache/prompt_cache.h"

#include <utility>

namespace potamoi::engine {
namespace {

// Debian's Abseil has its own string_view type (not std::string_view).
absl::string_view AsAbsl(std::string_view s) { return absl::string_view(s.data(), s.size()); }

}  // namespace

PromptCache::PromptCache(size_t capacity) : capacity_(capacity) {}

std::shared_ptr<const TextFeatures> PromptCache::Lookup(std::string_view key) {
  absl::MutexLock lock(&mu_);
  auto it = index_.find(AsAbsl(key));
  if (it == index_.end()) {
    ++misses_;
    return nullptr;
  }
  ++hits_;
  lru_.splice(lru_.begin(), lru_, it->second);
  return it->second->value;
}

void PromptCache::Insert(std::string_view key, std::shared_ptr<const TextFeatures> value) {
  if (capacity_ == 0 || value == nullptr) return;
  absl::MutexLock lock(&mu_);
  if (auto it = index_.find(AsAbsl(key)); it != index_.end()) {
    it->second->value = std::move(value);
    lru_.splice(lru_.begin(), lru_, it->second);
    return;
  }
  if (lru_.size() >= capacity_) {
    // Reuse the evicted node: no allocation for the list once the cache is full.
    auto last = std::prev(lru_.end());
    index_.erase(last->key);
    last->key.assign(key);
    last->value = std::move(value);
    lru_.splice(lru_.begin(), lru_, last);
  } else {
    lru_.push_front(Entry{std::string(key), std::move(value)});
  }
  index_.emplace(lru_.front().key, lru_.begin());
}

void PromptCache::Clear() {
  absl::MutexLock lock(&mu_);
  index_.clear();
  lru_.clear();
}

PromptCacheCounters PromptCache::counters() const {
  absl::MutexLock lock(&mu_);
  return {hits_, misses_, lru_.size()};
}

}  // namespace potamoi::engine
