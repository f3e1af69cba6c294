// Status, Result<T> (a value or an Error) and ErrorCode: how every Pomona call reports a failure,
// as a one-line message naming the file and the problem and a typed code (Status::code()):
// ErrorCode::kFailed (bad input, a failed run), kNoDevice (no usable Vulkan device),
// kUnsupported (the device lacks a capability). Factories return a Result instead of throwing
// from constructors, so callers decide how to report a failure; the code says what kind of
// failure it is without parsing the message (the CLI's exit code, a caller's fallback to
// another device).
#pragma once
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace pomona {

enum class ErrorCode {
  kFailed = 1,    // bad input or a failed run: the message names the file and the problem
  kNoDevice = 2,  // no usable Vulkan device (or not the one asked for)
  kUnsupported,   // the device or CPU lacks a capability the call needs
};
const char* ToString(ErrorCode c);  // "failed" | "no device" | "unsupported"

struct Error {
  std::string message;
  ErrorCode code = ErrorCode::kFailed;
};

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}
  Result(Error e) : v_(std::move(e)) {}

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  const std::string& error() const { return std::get<1>(v_).message; }
  ErrorCode code() const { return std::get<1>(v_).code; }  // only when !ok()
  const Error& error_info() const { return std::get<1>(v_); }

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
  ErrorCode code() const { return e_->code; }  // only when !ok()
  const Error& error_info() const { return *e_; }
  void value() const {
    if (e_) throw std::runtime_error(e_->message);
  }

 private:
  std::optional<Error> e_;
};

using Status = Result<void>;

inline Error Fail(std::string msg, ErrorCode code = ErrorCode::kFailed) { return Error{std::move(msg), code}; }

}  // namespace pomona

