// The actuator protocol (docs/actuator-protocol.md): how a motor-driver process
// plugs into the loop as its plant. Fixed-size little-endian UDP packets, each
// ending in a CRC-32 of the bytes before it. Header-only and dependency-free
// (with packet_bytes.hpp) so that a driver can include it alone.
//
//   StatePacket    driver -> loop, 312 bytes: measured joints, velocities, the run's key
//   CommandPacket  loop -> driver, 312 bytes: desired joints, accelerations, hold
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include "ctrkit/control/packet_bytes.hpp"

namespace ctrkit::control::actuator {

inline constexpr std::uint32_t kMagic = 0x41525443u;  // "CTRA" in little-endian bytes
inline constexpr std::uint8_t kVersion = 2;  // 2: the run's key in state packets
inline constexpr std::uint8_t kTypeState = 1;
inline constexpr std::uint8_t kTypeCommand = 2;
inline constexpr std::size_t kPacketSize = 312;
inline constexpr int kMaxJointsInPacket = 16;

/// StatePacket::flags bit 0: the driver has a fault (amplifier, limit switch,
/// e-stop); the loop holds and flags plant_lost.
inline constexpr std::uint32_t kStateFault = 1u;
/// CommandPacket::flags bit 0: the loop is holding; a driver may brake.
inline constexpr std::uint32_t kCommandHold = 1u;

struct StatePacket {
  std::uint8_t num_joints = 0;
  std::uint32_t session = 0;       ///< the driver's random non-zero id, new at each driver start
  std::uint32_t sequence = 0;      ///< increases by at least 1 per packet of the session
  std::uint32_t flags = 0;         ///< kStateFault
  std::uint32_t command_sequence = 0;  ///< of the last command applied (0: none yet)
  /// When the measurement was taken, ns, on the clock the motors run by (the
  /// driver's monotonic clock; an emulator's simulated time): the loop checks the
  /// velocities against the positions on it.
  std::uint64_t timestamp_ns = 0;
  double position[kMaxJointsInPacket] = {};  ///< rad and m
  double velocity[kMaxJointsInPacket] = {};  ///< rad/s and m/s
  /// The run's secret, given to the driver when the loop starts (ctrkit demo
  /// prints it): the loop takes no state packet without it.
  std::uint64_t key = 0;
};

struct CommandPacket {
  std::uint8_t num_joints = 0;
  std::uint32_t session = 0;       ///< the driver session this command is for
  std::uint32_t sequence = 0;      ///< the loop's, increasing
  std::uint32_t flags = 0;         ///< kCommandHold
  std::uint32_t safety = 0;        ///< the loop's safety flags (control/safety_flags.hpp)
  std::uint64_t timestamp_ns = 0;  ///< echoed from the newest state packet received
  double q_desired[kMaxJointsInPacket] = {};     ///< rad and m
  double acceleration[kMaxJointsInPacket] = {};  ///< the loop's PID output, rad/s^2 and m/s^2
  double dt = 0.0;                 ///< the loop period, s
};

enum class DecodeResult { kOk, kWrongSize, kBadMagic, kBadVersion, kBadType, kBadJoints, kBadChecksum, kNotFinite };

namespace detail {
// Layout of both packets: [0] magic u32, [4] version u8, [5] type u8,
// [6] num_joints u8, [7] reserved u8 = 0, [8] session u32, [12] sequence u32,
// [16] flags u32, [20] echo u32 (state: command_sequence; command: safety),
// [24] timestamp u64, [32] 16 x f64, [160] 16 x f64, [288] f64 dt (state: 0),
// [296] u64 key (command: 0), [304] u32 reserved = 0, [308] CRC-32 of bytes 0..307.
using packet::get32;
using packet::get64;
using packet::getf;
using packet::put32;
using packet::put64;
using packet::putf;

inline void encode(std::uint8_t type, std::uint8_t nj, std::uint32_t session, std::uint32_t seq, std::uint32_t flags,
                   std::uint32_t echo, std::uint64_t ts, const double* a, const double* b, double dt,
                   std::uint64_t key, unsigned char out[kPacketSize]) {
  std::memset(out, 0, kPacketSize);
  put32(out, kMagic);
  out[4] = kVersion;
  out[5] = type;
  out[6] = nj;
  put32(out + 8, session);
  put32(out + 12, seq);
  put32(out + 16, flags);
  put32(out + 20, echo);
  put64(out + 24, ts);
  for (int k = 0; k < kMaxJointsInPacket; ++k) {
    putf(out + 32 + 8 * k, a[k]);
    putf(out + 160 + 8 * k, b[k]);
  }
  putf(out + 288, dt);
  put64(out + 296, key);
  put32(out + kPacketSize - 4, packet::crc32(out, kPacketSize - 4));
}

inline DecodeResult check(const unsigned char* p, std::size_t n, std::uint8_t type, int expected_joints) {
  if (n != kPacketSize) return DecodeResult::kWrongSize;
  if (get32(p) != kMagic) return DecodeResult::kBadMagic;
  if (p[4] != kVersion) return DecodeResult::kBadVersion;
  if (p[5] != type || p[7] != 0 || get32(p + 304) != 0) return DecodeResult::kBadType;
  if (p[6] == 0 || p[6] > kMaxJointsInPacket || (expected_joints > 0 && p[6] != expected_joints))
    return DecodeResult::kBadJoints;
  if (packet::crc32(p, kPacketSize - 4) != get32(p + kPacketSize - 4)) return DecodeResult::kBadChecksum;
  return DecodeResult::kOk;
}

inline bool finite_block(const unsigned char* p, int n) {
  for (int k = 0; k < n; ++k)
    if (!std::isfinite(getf(p + 8 * k))) return false;
  return true;
}
}  // namespace detail

inline void encode(const StatePacket& s, unsigned char out[kPacketSize]) {
  detail::encode(kTypeState, s.num_joints, s.session, s.sequence, s.flags, s.command_sequence, s.timestamp_ns,
                 s.position, s.velocity, 0.0, s.key, out);
}

inline void encode(const CommandPacket& c, unsigned char out[kPacketSize]) {
  detail::encode(kTypeCommand, c.num_joints, c.session, c.sequence, c.flags, c.safety, c.timestamp_ns, c.q_desired,
                 c.acceleration, c.dt, 0, out);
}

/// `expected_joints` > 0: the packet must carry exactly that many joints.
inline DecodeResult decode(const unsigned char* p, std::size_t n, StatePacket& s, int expected_joints = 0) {
  const DecodeResult r = detail::check(p, n, kTypeState, expected_joints);
  if (r != DecodeResult::kOk) return r;
  s.num_joints = p[6];
  if (!detail::finite_block(p + 32, s.num_joints) || !detail::finite_block(p + 160, s.num_joints))
    return DecodeResult::kNotFinite;
  s.session = detail::get32(p + 8);
  s.sequence = detail::get32(p + 12);
  s.flags = detail::get32(p + 16);
  s.command_sequence = detail::get32(p + 20);
  s.timestamp_ns = detail::get64(p + 24);
  s.key = detail::get64(p + 296);
  for (int k = 0; k < kMaxJointsInPacket; ++k) {
    s.position[k] = k < s.num_joints ? detail::getf(p + 32 + 8 * k) : 0.0;
    s.velocity[k] = k < s.num_joints ? detail::getf(p + 160 + 8 * k) : 0.0;
  }
  return DecodeResult::kOk;
}

inline DecodeResult decode(const unsigned char* p, std::size_t n, CommandPacket& c, int expected_joints = 0) {
  const DecodeResult r = detail::check(p, n, kTypeCommand, expected_joints);
  if (r != DecodeResult::kOk) return r;
  c.num_joints = p[6];
  if (!detail::finite_block(p + 32, c.num_joints) || !detail::finite_block(p + 160, c.num_joints) ||
      !detail::finite_block(p + 288, 1))
    return DecodeResult::kNotFinite;
  c.session = detail::get32(p + 8);
  c.sequence = detail::get32(p + 12);
  c.flags = detail::get32(p + 16);
  c.safety = detail::get32(p + 20);
  c.timestamp_ns = detail::get64(p + 24);
  for (int k = 0; k < kMaxJointsInPacket; ++k) {
    c.q_desired[k] = k < c.num_joints ? detail::getf(p + 32 + 8 * k) : 0.0;
    c.acceleration[k] = k < c.num_joints ? detail::getf(p + 160 + 8 * k) : 0.0;
  }
  c.dt = detail::getf(p + 288);
  return DecodeResult::kOk;
}

}  // namespace ctrkit::control::actuator
