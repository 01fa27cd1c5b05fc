// The message of the error a call throws, for tests that compare messages: a
// call that wrongly succeeds yields `otherwise`, which fails the comparison with
// a readable value instead of an uncaught exception or a crash.
#pragma once

#include <string>

namespace ctrkit::testing {

template <class Error, class F>
std::string message_of(F&& call, const char* otherwise = "(no error)") {
  try {
    call();
  } catch (const Error& e) {
    return e.what();
  }
  return otherwise;
}

}  // namespace ctrkit::testing
