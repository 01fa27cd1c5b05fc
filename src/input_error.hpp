// The error the internal file readers throw: "where: what", without the file name,
// which each public loader puts in front and rethrows as its own error type.
#pragma once

#include <stdexcept>

namespace ctrkit::detail {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace ctrkit::detail
