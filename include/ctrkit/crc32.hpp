// CRC-32 (IEEE 802.3, as zlib computes it): the checksum of model files
// (docs/model-format.md) and of every network packet (docs/teleop-protocol.md,
// docs/actuator-protocol.md). Header-only and dependency-free, so that a device
// driver can include the protocol headers alone.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace ctrkit {

namespace detail {
constexpr std::array<std::uint32_t, 256> crc32_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
inline constexpr std::array<std::uint32_t, 256> kCrc32Table = crc32_table();
}  // namespace detail

/// The CRC of `size` bytes; `crc`: the CRC of the bytes before them, to checksum
/// a file in pieces (0 to start).
inline std::uint32_t crc32(const unsigned char* data, std::size_t size, std::uint32_t crc = 0) noexcept {
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = detail::kCrc32Table[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

}  // namespace ctrkit
