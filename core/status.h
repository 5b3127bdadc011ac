// Status and Result<T>: the one error type for untrusted input, shared by every layer.
//
// Programmer mistakes are asserts; anything that comes from a file, an upload or decoded bytes
// returns a Status with a stable code and a one-line message (Draco's shape). The HTTP layer maps
// codes to HTTP statuses in one table; the CLI prints the message and exits non-zero.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>

namespace veneer {

enum class StatusCode {
  kOk = 0,
  kInvalidInput,        // the input is well-formed but describes something we refuse (NaN, zero triangles)
  kUnsupportedFormat,   // not a format or feature we read (unknown magic, unsupported required extension)
  kUnsupportedVersion,  // a known format at a version we do not read
  kCorrupt,             // bytes do not parse (truncated, out-of-range index, bad JSON)
  kTooLarge,            // a size limit was hit (upload, decompressed size, counts)
  kNotFound,            // a referenced file, model or level does not exist
  kForbidden,           // refused by policy (external file reference from an upload, bad token)
  kCancelled,
  kIoError,             // the operating system failed to read or write
  kInternal,
};

// Stable lower-case name of a code ("invalid_input"); used in JSON errors and logs.
const char* status_code_name(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status ok() { return {}; }

  bool is_ok() const { return code_ == StatusCode::kOk; }
  explicit operator bool() const { return is_ok(); }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "code: message", for logs and the CLI.
  std::string to_string() const;
  // A copy with "context: " put in front of the message (the file name, for one).
  Status with_context(const std::string& context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status invalid_input(std::string m) { return {StatusCode::kInvalidInput, std::move(m)}; }
inline Status corrupt(std::string m) { return {StatusCode::kCorrupt, std::move(m)}; }
inline Status unsupported(std::string m) { return {StatusCode::kUnsupportedFormat, std::move(m)}; }
inline Status not_found(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status too_large(std::string m) { return {StatusCode::kTooLarge, std::move(m)}; }
inline Status forbidden(std::string m) { return {StatusCode::kForbidden, std::move(m)}; }
inline Status io_error(std::string m) { return {StatusCode::kIoError, std::move(m)}; }
inline Status internal_error(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit on purpose, like StatusOr
  Result(Status status) : status_(std::move(status)) { assert(!status_.is_ok()); }  // NOLINT

  bool is_ok() const { return value_.has_value(); }
  explicit operator bool() const { return is_ok(); }
  const Status& status() const { return status_; }
  T& value() & { assert(value_); return *value_; }
  const T& value() const& { assert(value_); return *value_; }
  T&& value() && { assert(value_); return std::move(*value_); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace veneer

#define VENEER_RETURN_IF_ERROR(expr)          \
  do {                                        \
    ::veneer::Status _veneer_st = (expr);     \
    if (!_veneer_st.is_ok()) return _veneer_st; \
  } while (0)
