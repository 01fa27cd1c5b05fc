// The core's one error for input it cannot use: a file, a joint vector, an
// argument out of its range. The message names the field and the value (and the
// file, for the file errors derived from it). Code that cannot use an input
// throws this; the Python bindings turn it into ctrkit.InputError (the command
// line's exit status 2).
#pragma once

#include <stdexcept>

namespace ctrkit {

/// Input the core cannot use, and why. A std::invalid_argument, so code written
/// against that keeps catching it.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace ctrkit
