#include "engine/tensor/arena.h"

#include <algorithm>

#include "engine/base/check.h"

namespace potamoi::engine {
namespace {

size_t RoundUp(size_t n) {
  return (n + Arena::kAlignment - 1) / Arena::kAlignment * Arena::kAlignment;
}

}  // namespace

Arena::Arena(size_t initial_bytes) {
  if (initial_bytes > 0) AddBlock(initial_bytes);
}

void Arena::AddBlock(size_t min_bytes) {
  Block b;
  b.size = RoundUp(std::max<size_t>(min_bytes, 1));
  b.storage.reset(new std::byte[b.size + kAlignment]);
  auto addr = reinterpret_cast<uintptr_t>(b.storage.get());
  b.base = b.storage.get() + (RoundUp(addr) - addr);
  blocks_.push_back(std::move(b));
  ++heap_allocations_;
}

void* Arena::AllocBytes(size_t bytes) {
  bytes = RoundUp(std::max<size_t>(bytes, 1));
  if (blocks_.empty()) {
    AddBlock(std::max<size_t>(bytes, 1 << 20));
    current_ = 0;
    offset_ = 0;
  }
  while (offset_ + bytes > blocks_[current_].size) {
    // Skip the tail of this block; count it so the consolidated size covers this pass.
    used_ += blocks_[current_].size - offset_;
    if (current_ + 1 == blocks_.size()) AddBlock(std::max(bytes, blocks_[current_].size));
    ++current_;
    offset_ = 0;
  }
  void* p = blocks_[current_].base + offset_;
  offset_ += bytes;
  used_ += bytes;
  high_water_ = std::max(high_water_, used_);
  return p;
}

void Arena::Rewind(const Marker& m) {
  POTAMOI_DCHECK(m.used <= used_);
  current_ = m.block;
  offset_ = m.offset;
  used_ = m.used;
}

void Arena::Reset() {
  if (blocks_.size() > 1) {
    blocks_.clear();
    AddBlock(high_water_);
  }
  current_ = 0;
  offset_ = 0;
  used_ = 0;
}

size_t Arena::capacity_bytes() const {
  size_t total = 0;
  for (const auto& b : blocks_) total += b.size;
  return total;
}

}  // namespace potamoi::engine
