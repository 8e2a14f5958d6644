// OpContext: what every kernel gets besides its tensors: the intra-op thread pool (may be
// null: run inline) and an arena for scratch (im2col buffers, attention scores), which
// the op rewinds before returning. No globals: both come from the Session.
#pragma once

#include "engine/base/thread_pool.h"
#include "engine/tensor/arena.h"

namespace potamoi::engine {

struct OpContext {
  ThreadPool* pool = nullptr;
  Arena* scratch = nullptr;  // required by ops that document scratch use

  int n_threads() const { return NumThreads(pool); }
};

}  // namespace potamoi::engine
