// The error the internal readers (JSON, YAML) throw: "where: what", without the
// file name. Each public loader catches it, puts the file in front and rethrows
// it as its file's error (RobotFileError, ... : ctrkit::InputError), so it never
// reaches a caller; one that did would be a bug in a loader, not bad input.
#pragma once

#include <stdexcept>

namespace ctrkit::detail {

class ReaderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace ctrkit::detail
