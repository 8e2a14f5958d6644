// POTAMOI_CHECK(cond) / POTAMOI_DCHECK(cond): abort with file, line and the condition
// when a programmer error is detected. Never use these for input validation: bad input
// is an absl::Status (see docs/style.md §3). POTAMOI_DCHECK compiles to nothing when
// NDEBUG is defined (Release builds), so kernels can assert freely.
//
//   POTAMOI_CHECK(n_threads > 0) << ...;   // (no streaming: the message is the condition)
//   POTAMOI_CHECK_EQ(a.numel(), b.numel());
#pragma once

#include <cstdio>
#include <cstdlib>

namespace potamoi::internal {

[[noreturn]] inline void CheckFailed(const char* file, int line, const char* what) {
  std::fprintf(stderr, "%s:%d: POTAMOI_CHECK failed: %s\n", file, line, what);
  std::fflush(stderr);
  std::abort();
}

}  // namespace potamoi::internal

#define POTAMOI_CHECK(cond)                                                   \
  do {                                                                        \
    if (!(cond)) ::potamoi::internal::CheckFailed(__FILE__, __LINE__, #cond); \
  } while (0)

#define POTAMOI_CHECK_EQ(a, b) POTAMOI_CHECK((a) == (b))
#define POTAMOI_CHECK_LE(a, b) POTAMOI_CHECK((a) <= (b))
#define POTAMOI_CHECK_LT(a, b) POTAMOI_CHECK((a) < (b))

#ifdef NDEBUG
#define POTAMOI_DCHECK(cond) \
  do {                       \
    (void)sizeof(!(cond));   \
  } while (0)
#else
#define POTAMOI_DCHECK(cond) POTAMOI_CHECK(cond)
#endif
#define POTAMOI_DCHECK_EQ(a, b) POTAMOI_DCHECK((a) == (b))
