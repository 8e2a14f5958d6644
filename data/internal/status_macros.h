// Status propagation macros private to potamoi::data (data/ may not depend on engine/,
// whose base/status_macros.h has the project-wide POTAMOI_RETURN_IF_ERROR).
#pragma once

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define POTAMOI_DATA_RETURN_IF_ERROR(expr)                       \
  do {                                                           \
    ::absl::Status potamoi_data_status_ = (expr);                \
    if (!potamoi_data_status_.ok()) return potamoi_data_status_; \
  } while (false)

#define POTAMOI_DATA_CONCAT_INNER(a, b) a##b
#define POTAMOI_DATA_CONCAT(a, b) POTAMOI_DATA_CONCAT_INNER(a, b)

// POTAMOI_DATA_ASSIGN_OR_RETURN(auto x, Foo()); `lhs` may be a declaration.
#define POTAMOI_DATA_ASSIGN_OR_RETURN(lhs, expr) \
  POTAMOI_DATA_ASSIGN_OR_RETURN_IMPL(POTAMOI_DATA_CONCAT(potamoi_data_or_, __LINE__), lhs, expr)

#define POTAMOI_DATA_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                       \
  if (!tmp.ok()) return std::move(tmp).status();           \
  lhs = std::move(tmp).value()
