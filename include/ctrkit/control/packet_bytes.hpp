// What the network protocols (the master protocol, docs/teleop-protocol.md, and
// the actuator protocol, docs/actuator-protocol.md) share: little-endian field
// access by memcpy (no alignment or aliasing assumptions), and the CRC-32 that
// ends every packet (ctrkit/crc32.hpp). Header-only, so that a device driver
// can include the protocol headers alone.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ctrkit/crc32.hpp"

namespace ctrkit::control::packet {

inline void put32(unsigned char* p, std::uint32_t v) { std::memcpy(p, &v, 4); }
inline void put64(unsigned char* p, std::uint64_t v) { std::memcpy(p, &v, 8); }
inline void putf(unsigned char* p, double v) { std::memcpy(p, &v, 8); }
inline std::uint32_t get32(const unsigned char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
inline std::uint64_t get64(const unsigned char* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}
inline double getf(const unsigned char* p) {
  double v;
  std::memcpy(&v, p, 8);
  return v;
}

using ctrkit::crc32;

}  // namespace ctrkit::control::packet
