// Errors a user can fix (a missing file, a bad option, a malformed input) are
// thrown as posetalk::Error and reach main() as one line on stderr. Broken
// invariants inside posetalk are CHECKs that abort; the two are never mixed.
#pragma once

#include <fmt/format.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace posetalk {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// An option's value is malformed or out of its range ("--crf 99", "--frames
// 5-x", "-D camera"): bad usage, which exits 2 as CLI11's own usage errors
// do; a file an option names that is missing or malformed is bad input (an
// Error, exit 1).
class UsageError : public Error {
 public:
  using Error::Error;
};

// Throws an Error whose message is "<subject>: <what is wrong>".
template <typename... Args>
[[noreturn]] void fail(fmt::format_string<Args...> format, Args&&... args) {
  throw Error(fmt::format(format, std::forward<Args>(args)...));
}

// Throws a UsageError: "<option> <value>: <what was expected>".
template <typename... Args>
[[noreturn]] void failUsage(fmt::format_string<Args...> format, Args&&... args) {
  throw UsageError(fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace posetalk

#define POSETALK_CHECK(cond)                                                              \
  do {                                                                                    \
    if (!(cond)) {                                                                        \
      std::fprintf(stderr, "posetalk: internal error: %s:%d: CHECK(%s) failed\n", __FILE__, \
                   __LINE__, #cond);                                                      \
      std::abort();                                                                       \
    }                                                                                     \
  } while (0)
