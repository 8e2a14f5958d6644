// Status propagation macros private to the client (client/ may not depend on engine/,
// whose base/status_macros.h has the project-wide POTAMOI_RETURN_IF_ERROR).
#pragma once

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define POTAMOI_CLIENT_RETURN_IF_ERROR(expr)                         \
  do {                                                               \
    ::absl::Status potamoi_client_status_ = (expr);                  \
    if (!potamoi_client_status_.ok()) return potamoi_client_status_; \
  } while (false)

#define POTAMOI_CLIENT_CONCAT_INNER(a, b) a##b
#define POTAMOI_CLIENT_CONCAT(a, b) POTAMOI_CLIENT_CONCAT_INNER(a, b)

// POTAMOI_CLIENT_ASSIGN_OR_RETURN(auto x, Foo()); `lhs` may be a declaration.
#define POTAMOI_CLIENT_ASSIGN_OR_RETURN(lhs, expr)                                               \
  POTAMOI_CLIENT_ASSIGN_OR_RETURN_IMPL(POTAMOI_CLIENT_CONCAT(potamoi_client_or_, __LINE__), lhs, \
                                       expr)

#define POTAMOI_CLIENT_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                         \
  if (!tmp.ok()) return std::move(tmp).status();             \
  lhs = std::move(tmp).value()
