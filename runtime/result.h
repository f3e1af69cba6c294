// Result<T>: a value or a one-line error message. Factories return it instead of throwing
// from constructors, so callers decide how to report a failure.
#pragma once
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace pomona {

struct Error {
  std::string message;
};

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}
  Result(Error e) : v_(std::move(e)) {}

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  const std::string& error() const { return std::get<1>(v_).message; }

  T& value() & { check(); return std::get<0>(v_); }
  T&& value() && { check(); return std::get<0>(std::move(v_)); }
  const T& value() const& { check(); return std::get<0>(v_); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  void check() const {
    if (!ok()) throw std::runtime_error(std::get<1>(v_).message);
  }
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error e) : e_(std::move(e)) {}
  bool ok() const { return !e_.has_value(); }
  explicit operator bool() const { return ok(); }
  const std::string& error() const { return e_->message; }
  void value() const {
    if (e_) throw std::runtime_error(e_->message);
  }

 private:
  std::optional<Error> e_;
};

using Status = Result<void>;

inline Error Fail(std::string msg) { return Error{std::move(msg)}; }

}  // namespace pomona

// Propagate an error from an expression returning Result/Status.
#define POMONA_TRY(expr)                                   \
  do {                                                     \
    auto&& _r = (expr);                                    \
    if (!_r.ok()) return ::pomona::Fail(_r.error());       \
  } while (0)

#define POMONA_CONCAT_(a, b) a##b
#define POMONA_CONCAT(a, b) POMONA_CONCAT_(a, b)
// auto x = POMONA_ASSIGN(expr): unwrap or return the error.
#define POMONA_ASSIGN_IMPL(tmp, lhs, expr)                 \
  auto tmp = (expr);                                       \
  if (!tmp.ok()) return ::pomona::Fail(tmp.error());       \
  lhs = std::move(tmp).value()
#define POMONA_ASSIGN(lhs, expr) POMONA_ASSIGN_IMPL(POMONA_CONCAT(_res_, __LINE__), lhs, expr)
