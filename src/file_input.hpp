// Reading a whole input file without trusting it: only regular files are read (a
// FIFO would block, a device such as /dev/zero never ends), the size is capped, and
// the open never blocks. Internal to the library.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace ctrkit::detail {

/// Why a file could not be read; the message does not name the file (callers do).
class FileInputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The bytes of the regular file at `path`, at most `max_bytes` of them; `kind`
/// names the file type in the size message ("robot file").
std::string read_regular_file(const std::string& path, std::size_t max_bytes, const char* kind);

/// "1 MiB", "64 MiB", "2 GiB" for a power-of-two byte count, else "N bytes".
std::string byte_size_text(std::size_t bytes);

}  // namespace ctrkit::detail
