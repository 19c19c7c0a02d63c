#pragma once
// Errors as values: every fallible library call returns Result<T> (or Status); the tools turn
// an Error into a one-line message and an exit code. The library never exits or throws for
// bad input.

#include <cstdint>
#include <string>
#include <utility>
#include <variant>

#include "lidarq/quote_bytes.hpp"

namespace lidarq {

enum class Errc {
  invalid_argument,  // a configuration value out of range, sizes that do not fit
  io,                // a file could not be opened, read or written
  parse,             // a file's contents are malformed
  unsupported,       // a valid input this build cannot handle
  no_device,         // no usable Vulkan device
  vulkan,            // a Vulkan call failed (vk_result says how)
  device_lost,       // VK_ERROR_DEVICE_LOST: the device must be recreated
  out_of_memory,     // host or device memory exhausted
  internal,          // a bug: an invariant of the library did not hold
};

/// The name of an error code, for messages and JSON error records.
const char* errc_name(Errc code);

/// What went wrong, readable on one line, with the VkResult when Vulkan said so.
struct Error {
  Errc code = Errc::internal;
  std::string message;
  int32_t vk_result = 0;

  /// A copy whose message is prefixed with `context: ` (a file name, a stage). The context is
  /// escaped (quote_bytes): a file name may be any bytes, and a message must stay UTF-8.
  Error with_context(const std::string& context) const {
    return Error{code, quote_bytes(context) + ": " + message, vk_result};
  }
};

/// Builds an Error; the usual way to fail: `return fail(Errc::parse, "line 3: ...")`.
inline Error fail(Errc code, std::string message, int32_t vk_result = 0) {
  return Error{code, std::move(message), vk_result};
}

/// A value or an Error.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}
  Result(Error error) : v_(std::move(error)) {}

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

/// Success or an Error, for calls that return nothing.
template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), ok_(false) {}

  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }

 private:
  Error error_;
  bool ok_ = true;
};

using Status = Result<void>;

}  // namespace lidarq

/// Returns the error of a Result expression from the enclosing function.
#define LIDARQ_TRY(expr)                                  \
  do {                                                    \
    auto&& lidarq_try_result_ = (expr);                   \
    if (!lidarq_try_result_.ok()) return lidarq_try_result_.error(); \
  } while (0)
