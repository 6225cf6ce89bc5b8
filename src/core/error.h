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

// Throws an Error whose message is "<subject>: <what is wrong>".
template <typename... Args>
[[noreturn]] void fail(fmt::format_string<Args...> format, Args&&... args) {
  throw Error(fmt::format(format, std::forward<Args>(args)...));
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
