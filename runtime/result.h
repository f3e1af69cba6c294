// Result<T> and Status (pomona/status.h, the public definitions) and the macros the project's
// own code propagates them with.
#pragma once
#include "pomona/status.h"

// Propagate an error from an expression returning Result/Status.
#define POMONA_TRY(expr)                                   \
  do {                                                     \
    auto&& _r = (expr);                                    \
    if (!_r.ok()) return _r.error_info();                  \
  } while (0)

#define POMONA_CONCAT_(a, b) a##b
#define POMONA_CONCAT(a, b) POMONA_CONCAT_(a, b)
// auto x = POMONA_ASSIGN(expr): unwrap or return the error.
#define POMONA_ASSIGN_IMPL(tmp, lhs, expr)                 \
  auto tmp = (expr);                                       \
  if (!tmp.ok()) return tmp.error_info();                  \
  lhs = std::move(tmp).value()
#define POMONA_ASSIGN(lhs, expr) POMONA_ASSIGN_IMPL(POMONA_CONCAT(_res_, __LINE__), lhs, expr)
