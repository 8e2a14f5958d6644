// POTAMOI_RETURN_IF_ERROR / POTAMOI_ASSIGN_OR_RETURN: early returns on absl errors.
//
//   absl::Status Load() {
//     POTAMOI_RETURN_IF_ERROR(CheckHeader());
//     POTAMOI_ASSIGN_OR_RETURN(auto file, WeightFile::Open(path));
//     POTAMOI_ASSIGN_OR_RETURN(header_, ParseHeader(file));   // assigns to an lvalue
//     ...
//   }
//
// Debian's Abseil (20220623) ships no such macros. Both evaluate the expression once.
// POTAMOI_ASSIGN_OR_RETURN declares a hidden temporary, so use it at most once per
// source line.
#pragma once

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define POTAMOI_RETURN_IF_ERROR(expr)                  \
  do {                                                 \
    const ::absl::Status potamoi_status_ = (expr);     \
    if (!potamoi_status_.ok()) return potamoi_status_; \
  } while (0)

#define POTAMOI_INTERNAL_CONCAT2(a, b) a##b
#define POTAMOI_INTERNAL_CONCAT(a, b) POTAMOI_INTERNAL_CONCAT2(a, b)

#define POTAMOI_ASSIGN_OR_RETURN(lhs, expr) \
  POTAMOI_INTERNAL_ASSIGN_OR_RETURN(POTAMOI_INTERNAL_CONCAT(potamoi_statusor_, __LINE__), lhs, expr)

#define POTAMOI_INTERNAL_ASSIGN_OR_RETURN(tmp, lhs, expr) \
  auto tmp = (expr);                                      \
  if (!tmp.ok()) return std::move(tmp).status();          \
  lhs = std::move(tmp).value()
