// core/result.hpp: the one error convention of lvmagp.
//
// Expected failures (no stars, no solve, a fit that does not converge, a device time-out, a bad
// config key) are returned as core::Result<T>: a value or a core::Error{code, message}. No lvmagp
// API throws; adapters catch what a dependency throws (yaml-cpp, nlohmann-json) and return an
// Error. Caller bugs (a violated precondition) assert. Poor quality is not failure: it stays in
// the returned value (flags, a status field). Result is tl::expected (Debian libexpected-dev),
// shaped like std::expected so it can become an alias under C++23.
#pragma once

#include <string>
#include <string_view>
#include <utility>

#include <tl/expected.hpp>

namespace lvmagp::core {

// What kind of failure an Error is; the message says the details.
enum class ErrorCode {
  kInvalidArgument,  // the caller passed a value outside its domain (Dec > 90, exptime < 0)
  kOutOfRange,       // a valid value the device or model cannot reach (below the altitude limit)
  kNotFound,         // a file, HDU, key, actor or star that is not there
  kIo,               // reading or writing failed (truncated file, disk error)
  kParse,            // text that is not of the expected form (config, sexagesimal, JSON)
  kNotConverged,     // an iterative fit or search ended without an answer
  kTimeout,          // an operation did not finish within its time limit
  kBusy,             // the resource is doing something else (expose while exposing)
  kCancelled,        // the operation was stopped on request
  kUnavailable,      // a service or program is missing (broker down, solve-field not installed)
  kInternal,         // a dependency failed in a way that should not happen
};

// A short, stable name of the code ("invalid_argument"), for logs and replies.
std::string_view to_string(ErrorCode code);

// An expected failure: what kind, and a message that names the problem (the file, the key, the
// value and the rule it breaks).
struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;

  // "invalid_argument: Dec 95 is outside [-90, 90]".
  std::string brief() const;
};

template <class T>
using Result = tl::expected<T, Error>;

// A Result<void> for operations that only succeed or fail.
using Status = Result<void>;

// Builds the failed alternative of any Result: `return core::fail(ErrorCode::kParse, "...")`.
inline tl::unexpected<Error> fail(ErrorCode code, std::string message) {
  return tl::unexpected<Error>(Error{code, std::move(message)});
}

// The success value of a Status.
inline Status ok() { return {}; }

}  // namespace lvmagp::core
