// SHA-256 (FIPS 180-4), for the robot identity hash. Internal to the library.
#pragma once

#include <string>

namespace ctrkit::detail {

/// The digest of `bytes` as 64 lowercase hexadecimal digits.
std::string sha256_hex(const std::string& bytes);

}  // namespace ctrkit::detail
