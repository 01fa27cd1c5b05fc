#include "ctrkit/control/actuator_protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

using namespace ctrkit::control::actuator;

TEST(ActuatorProtocol, RoundTrips) {
  StatePacket s;
  s.num_joints = 5;
  s.session = 0xABCDEF01u;
  s.sequence = 7;
  s.flags = kStateFault;
  s.command_sequence = 6;
  s.timestamp_ns = 123456789012345ull;
  s.position[4] = -0.05;
  s.velocity[0] = 0.25;
  s.key = 0x0123456789ABCDEFull;
  unsigned char buf[kPacketSize];
  encode(s, buf);
  StatePacket r;
  ASSERT_EQ(decode(buf, kPacketSize, r, 5), DecodeResult::kOk);
  EXPECT_EQ(r.session, s.session);
  EXPECT_EQ(r.sequence, 7u);
  EXPECT_EQ(r.flags, kStateFault);
  EXPECT_EQ(r.command_sequence, 6u);
  EXPECT_EQ(r.timestamp_ns, s.timestamp_ns);
  EXPECT_EQ(r.position[4], -0.05);
  EXPECT_EQ(r.velocity[0], 0.25);
  EXPECT_EQ(r.key, s.key);
  CommandPacket c;
  c.num_joints = 5;
  c.session = 3;
  c.sequence = 9;
  c.flags = kCommandHold;
  c.safety = 1u << 7;
  c.q_desired[1] = 1.5;
  c.acceleration[3] = -2.0;
  c.dt = 1e-3;
  encode(c, buf);
  CommandPacket d;
  ASSERT_EQ(decode(buf, kPacketSize, d, 5), DecodeResult::kOk);
  EXPECT_EQ(d.q_desired[1], 1.5);
  EXPECT_EQ(d.acceleration[3], -2.0);
  EXPECT_EQ(d.dt, 1e-3);
  EXPECT_EQ(d.safety, 1u << 7);
}

TEST(ActuatorProtocol, EachBadPacketHasItsReason) {
  StatePacket s;
  s.num_joints = 5;
  s.session = 1;
  unsigned char good[kPacketSize], bad[kPacketSize];
  encode(s, good);
  StatePacket r;
  EXPECT_EQ(decode(good, kPacketSize - 1, r), DecodeResult::kWrongSize);
  auto with = [&](int at, unsigned char v) {
    std::memcpy(bad, good, kPacketSize);
    bad[at] = v;
    return decode(bad, kPacketSize, r, 5);
  };
  EXPECT_EQ(with(0, 0), DecodeResult::kBadMagic);
  EXPECT_EQ(with(4, 1), DecodeResult::kBadVersion);  // version 1 had no key
  EXPECT_EQ(with(5, kTypeCommand), DecodeResult::kBadType);
  EXPECT_EQ(with(6, 4), DecodeResult::kBadJoints);  // not the robot's 5
  EXPECT_EQ(with(6, 17), DecodeResult::kBadJoints);
  EXPECT_EQ(with(40, 0x5A), DecodeResult::kBadChecksum);
  s.position[2] = std::numeric_limits<double>::quiet_NaN();
  encode(s, bad);
  EXPECT_EQ(decode(bad, kPacketSize, r, 5), DecodeResult::kNotFinite);
  s.position[2] = 0.0;
  s.position[9] = std::numeric_limits<double>::infinity();  // beyond num_joints: ignored, zeroed
  encode(s, bad);
  ASSERT_EQ(decode(bad, kPacketSize, r, 5), DecodeResult::kOk);
  EXPECT_EQ(r.position[9], 0.0);
}

// Fuzz: random and mutated datagrams never crash the decoders, and whatever
// decodes is finite in its joints. (Run under ASan/UBSan by tools/run_sanitizers.sh.)
TEST(ActuatorProtocol, FuzzedDatagramsAreRefusedOrFinite) {
  std::mt19937_64 rng(9);
  StatePacket s;
  s.num_joints = 5;
  s.session = 1;
  unsigned char good[kPacketSize];
  encode(s, good);
  int ok = 0;
  for (int k = 0; k < 200000; ++k) {
    unsigned char buf[kPacketSize + 8];
    std::size_t n = kPacketSize;
    if (k % 3 == 0) {
      n = rng() % sizeof buf;
      for (std::size_t i = 0; i < n; ++i) buf[i] = static_cast<unsigned char>(rng());
    } else {
      std::memcpy(buf, good, kPacketSize);
      for (int m = 0; m < 1 + static_cast<int>(rng() % 4); ++m) buf[rng() % kPacketSize] ^= static_cast<unsigned char>(rng() | 1);
      if (k % 3 == 2) {  // re-sign so the CRC passes and the field checks are reached
        const std::uint32_t crc = ctrkit::crc32(buf, kPacketSize - 4);
        std::memcpy(buf + kPacketSize - 4, &crc, 4);
      }
    }
    StatePacket r;
    CommandPacket c;
    if (decode(buf, n, r) == DecodeResult::kOk) {
      ++ok;
      for (int j = 0; j < r.num_joints; ++j) ASSERT_TRUE(std::isfinite(r.position[j]) && std::isfinite(r.velocity[j]));
    }
    decode(buf, n, c);
  }
  EXPECT_GT(ok, 0);
}
