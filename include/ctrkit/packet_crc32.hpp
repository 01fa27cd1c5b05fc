// The CRC-32 that ends every packet of the network protocols (the master
// protocol, docs/teleop-protocol.md, and the actuator protocol,
// docs/actuator-protocol.md): IEEE 802.3, as zlib computes it. Bitwise and
// header-only, so a device driver can include it (or copy it) alone.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ctrkit {

inline std::uint32_t packet_crc32(const unsigned char* data, std::size_t n) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= data[i];
    for (int k = 0; k < 8; ++k) crc = (crc & 1u) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
  }
  return ~crc;
}

}  // namespace ctrkit
