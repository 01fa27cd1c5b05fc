// Reading an input file without trusting it, for any reader of the library or
// of the Python package (CSV files too): only regular files (a FIFO would block,
// /dev/zero never ends), opened without blocking, the size capped before and
// while reading.
#pragma once

#include <cstddef>
#include <string>

#include "ctrkit/input_error.hpp"

namespace ctrkit {

/// The bytes of the regular file at `path`, at most `max_bytes` of them. Throws
/// InputError "PATH: why" (not a regular file, too large, unreadable); `kind`
/// names the file in the size message ("trajectory file").
std::string read_input_file(const std::string& path, std::size_t max_bytes, const std::string& kind);

}  // namespace ctrkit
