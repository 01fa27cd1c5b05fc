// The network master protocol (docs/teleop-protocol.md): fixed-size binary UDP
// packets, little-endian, each ending in a CRC-32 of the bytes before it.
// Header-only and dependency-free so that a master device driver can include it
// alone (with packet_bytes.hpp and crc32.hpp, or its own copy of the standard CRC-32).
//
//   PosePacket     master -> slave, 80 bytes: the master tip pose
//   FeedbackPacket slave -> master, 88 bytes: force feedback and the slave tip
//
// Sessions: a master picks a random non-zero session id at each start. The
// slave follows one session at a time; another session is taken only once the
// followed one has been silent for the session timeout (a restarted master
// reconnects that way, a stranger cannot cut in while the master streams).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include "ctrkit/control/packet_bytes.hpp"

namespace ctrkit::control::teleop {

inline constexpr std::uint32_t kMagic = 0x50525443u;  // "CTRP" in little-endian bytes
inline constexpr std::uint8_t kVersion = 2;  // 2: sessions
inline constexpr std::uint8_t kTypePose = 1;
inline constexpr std::uint8_t kTypeFeedback = 2;
inline constexpr std::size_t kPoseSize = 80;
inline constexpr std::size_t kFeedbackSize = 88;

struct PosePacket {
  std::uint32_t session = 0;      ///< the master's random non-zero id, new at each master start
  std::uint32_t sequence = 0;     ///< increases by at least 1 per packet of the session
  std::uint32_t flags = 0;        ///< bit 0: clutch pressed (the slave holds)
  std::uint64_t timestamp_ns = 0; ///< the sender's monotonic clock
  double position[3] = {};        ///< m, slave base frame
  double tangent[3] = {0, 0, 1};
};

struct FeedbackPacket {
  std::uint32_t session = 0;       ///< of the pose packet this answers
  std::uint32_t sequence = 0;      ///< of the pose packet this answers
  std::uint32_t status = 0;        ///< the loop's safety flags of the last cycle
  std::uint64_t timestamp_ns = 0;  ///< echoed from that pose packet
  double force[3] = {};            ///< N, to render on the master
  double slave_position[3] = {};   ///< m
  std::uint32_t cycles = 0;        ///< loop cycles so far (low 32 bits)
};

enum class DecodeResult { kOk, kWrongSize, kBadMagic, kBadVersion, kBadType, kBadChecksum, kNotFinite, kNoSession };

namespace detail {
using packet::get32;
using packet::get64;
using packet::getf;
using packet::put32;
using packet::put64;
using packet::putf;
inline void header(unsigned char* p, std::uint8_t type) {
  put32(p, kMagic);
  p[4] = kVersion;
  p[5] = type;
  p[6] = p[7] = 0;
}
inline DecodeResult check(const unsigned char* p, std::size_t n, std::size_t size, std::uint8_t type) {
  if (n != size) return DecodeResult::kWrongSize;
  if (get32(p) != kMagic) return DecodeResult::kBadMagic;
  if (p[4] != kVersion) return DecodeResult::kBadVersion;
  if (p[5] != type) return DecodeResult::kBadType;
  if (packet::crc32(p, size - 4) != get32(p + size - 4)) return DecodeResult::kBadChecksum;
  return DecodeResult::kOk;
}
}  // namespace detail

// Layout: [0] magic, [4] version, [5] type, [6] reserved (2), [8] sequence,
// [12] flags/status, [16] timestamp, [24..] doubles; pose: [72] session;
// feedback: [72] cycles, [76] session; [size-4] CRC-32.
inline void encode(const PosePacket& m, unsigned char out[kPoseSize]) {
  std::memset(out, 0, kPoseSize);
  detail::header(out, kTypePose);
  detail::put32(out + 8, m.sequence);
  detail::put32(out + 12, m.flags);
  detail::put64(out + 16, m.timestamp_ns);
  for (int k = 0; k < 3; ++k) {
    detail::putf(out + 24 + 8 * k, m.position[k]);
    detail::putf(out + 48 + 8 * k, m.tangent[k]);
  }
  detail::put32(out + 72, m.session);
  detail::put32(out + kPoseSize - 4, packet::crc32(out, kPoseSize - 4));
}

inline DecodeResult decode(const unsigned char* p, std::size_t n, PosePacket& m) {
  const DecodeResult r = detail::check(p, n, kPoseSize, kTypePose);
  if (r != DecodeResult::kOk) return r;
  m.session = detail::get32(p + 72);
  if (m.session == 0) return DecodeResult::kNoSession;
  m.sequence = detail::get32(p + 8);
  m.flags = detail::get32(p + 12);
  m.timestamp_ns = detail::get64(p + 16);
  for (int k = 0; k < 3; ++k) {
    m.position[k] = detail::getf(p + 24 + 8 * k);
    m.tangent[k] = detail::getf(p + 48 + 8 * k);
    if (!std::isfinite(m.position[k]) || !std::isfinite(m.tangent[k])) return DecodeResult::kNotFinite;
  }
  return DecodeResult::kOk;
}

inline void encode(const FeedbackPacket& f, unsigned char out[kFeedbackSize]) {
  std::memset(out, 0, kFeedbackSize);
  detail::header(out, kTypeFeedback);
  detail::put32(out + 8, f.sequence);
  detail::put32(out + 12, f.status);
  detail::put64(out + 16, f.timestamp_ns);
  for (int k = 0; k < 3; ++k) {
    detail::putf(out + 24 + 8 * k, f.force[k]);
    detail::putf(out + 48 + 8 * k, f.slave_position[k]);
  }
  detail::put32(out + 72, f.cycles);
  detail::put32(out + 76, f.session);
  detail::put32(out + kFeedbackSize - 4, packet::crc32(out, kFeedbackSize - 4));
}

inline DecodeResult decode(const unsigned char* p, std::size_t n, FeedbackPacket& f) {
  const DecodeResult r = detail::check(p, n, kFeedbackSize, kTypeFeedback);
  if (r != DecodeResult::kOk) return r;
  f.sequence = detail::get32(p + 8);
  f.status = detail::get32(p + 12);
  f.timestamp_ns = detail::get64(p + 16);
  for (int k = 0; k < 3; ++k) {
    f.force[k] = detail::getf(p + 24 + 8 * k);
    f.slave_position[k] = detail::getf(p + 48 + 8 * k);
  }
  f.cycles = detail::get32(p + 72);
  f.session = detail::get32(p + 76);
  return DecodeResult::kOk;
}

}  // namespace ctrkit::control::teleop
