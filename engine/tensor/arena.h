// Arena: a bump allocator for the scratch memory of one Session.
//
// A forward pass allocates its activations and temporaries from the arena; Reset() at
// the start of the next pass makes everything reusable. Lifetimes inside a pass are
// LIFO: take a Mark(), allocate temporaries, Rewind() to the mark (ArenaScope does this
// for a C++ scope). The first pass sizes the arena: when a request does not fit the
// current block, an overflow block is taken from the heap; the next Reset() replaces all
// blocks by one block of the high-water size, so later passes of the same (or smaller)
// shape make no heap allocation at all (heap_allocations() stops growing).
//
// Every allocation is 64-byte aligned (one cache line; enough for AVX-512 loads).
// Not thread-safe: one Session, one thread of control. Kernels running on a ThreadPool
// receive pointers allocated before the ParallelFor.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace potamoi::engine {

class Arena {
 public:
  static constexpr size_t kAlignment = 64;

  struct Marker {
    size_t block = 0, offset = 0, used = 0;
  };

  explicit Arena(size_t initial_bytes = 0);
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;

  void* AllocBytes(size_t bytes);
  float* AllocFloats(int64_t n) { return static_cast<float*>(AllocBytes(n * sizeof(float))); }
  template <typename T>
  T* Alloc(int64_t n) {
    return static_cast<T*>(AllocBytes(n * sizeof(T)));
  }

  Marker Mark() const { return {current_, offset_, used_}; }
  // Frees everything allocated after `m` (LIFO).
  void Rewind(const Marker& m);
  // Frees everything; consolidates overflow blocks into one block of the high-water size.
  void Reset();

  size_t used_bytes() const { return used_; }
  size_t high_water_bytes() const { return high_water_; }
  size_t capacity_bytes() const;
  uint64_t heap_allocations() const { return heap_allocations_; }

 private:
  struct Block {
    std::unique_ptr<std::byte[]> storage;
    std::byte* base = nullptr;  // aligned start
    size_t size = 0;
  };
  void AddBlock(size_t min_bytes);

  std::vector<Block> blocks_;
  size_t current_ = 0;  // index into blocks_
  size_t offset_ = 0;   // bytes used in blocks_[current_]
  size_t used_ = 0;     // bytes used in all blocks, tails skipped on overflow included
  size_t high_water_ = 0;
  uint64_t heap_allocations_ = 0;
};

// Rewinds `arena` to the point of construction when the scope ends.
class ArenaScope {
 public:
  explicit ArenaScope(Arena& arena) : arena_(arena), mark_(arena.Mark()) {}
  ~ArenaScope() { arena_.Rewind(mark_); }
  ArenaScope(const ArenaScope&) = delete;
  ArenaScope& operator=(const ArenaScope&) = delete;

 private:
  Arena& arena_;
  Arena::Marker mark_;
};

}  // namespace potamoi::engine
