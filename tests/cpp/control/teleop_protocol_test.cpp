#include "ctrkit/control/teleop_protocol.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "ctrkit/model_file.hpp"

using namespace ctrkit::control::teleop;

TEST(TeleopProtocol, RoundTripsAndMatchesTheLibraryCrc) {
  PosePacket p;
  p.session = 0xC0FFEEu;
  p.sequence = 42;
  p.flags = 1;
  p.timestamp_ns = 123456789012345ull;
  p.position[0] = 0.01;
  p.tangent[2] = -1.0;
  unsigned char buf[kPoseSize];
  encode(p, buf);
  PosePacket q;
  ASSERT_EQ(decode(buf, kPoseSize, q), DecodeResult::kOk);
  EXPECT_EQ(q.session, 0xC0FFEEu);
  EXPECT_EQ(q.sequence, 42u);
  EXPECT_EQ(q.flags, 1u);
  EXPECT_EQ(q.timestamp_ns, p.timestamp_ns);
  EXPECT_EQ(q.position[0], 0.01);
  EXPECT_EQ(q.tangent[2], -1.0);
  EXPECT_EQ(ctrkit::control::packet::get32(buf + kPoseSize - 4), ctrkit::crc32(buf, kPoseSize - 4));
  FeedbackPacket f;
  f.session = 9;
  f.force[1] = 2.5;
  f.cycles = 7;
  unsigned char fb[kFeedbackSize];
  encode(f, fb);
  FeedbackPacket g;
  ASSERT_EQ(decode(fb, kFeedbackSize, g), DecodeResult::kOk);
  EXPECT_EQ(g.force[1], 2.5);
  EXPECT_EQ(g.cycles, 7u);
  EXPECT_EQ(g.session, 9u);
}

TEST(TeleopProtocol, EachBadPacketHasItsReason) {
  PosePacket p;
  unsigned char none[kPoseSize];
  encode(p, none);
  PosePacket r;
  EXPECT_EQ(decode(none, kPoseSize, r), DecodeResult::kNoSession);  // session 0 is not a session
  p.session = 1;
  unsigned char buf[kPoseSize];
  encode(p, buf);
  PosePacket q;
  EXPECT_EQ(decode(buf, kPoseSize - 1, q), DecodeResult::kWrongSize);
  EXPECT_EQ(decode(buf, kPoseSize + 1, q), DecodeResult::kWrongSize);
  unsigned char bad[kPoseSize];
  std::memcpy(bad, buf, kPoseSize);
  bad[0] ^= 1;
  EXPECT_EQ(decode(bad, kPoseSize, q), DecodeResult::kBadMagic);
  std::memcpy(bad, buf, kPoseSize);
  bad[4] = 9;
  EXPECT_EQ(decode(bad, kPoseSize, q), DecodeResult::kBadVersion);
  std::memcpy(bad, buf, kPoseSize);
  bad[5] = kTypeFeedback;
  EXPECT_EQ(decode(bad, kPoseSize, q), DecodeResult::kBadType);
  std::memcpy(bad, buf, kPoseSize);
  bad[30] ^= 0x40;
  EXPECT_EQ(decode(bad, kPoseSize, q), DecodeResult::kBadChecksum);
  p.position[1] = NAN;
  encode(p, buf);
  EXPECT_EQ(decode(buf, kPoseSize, q), DecodeResult::kNotFinite);
}

// 200 000 random and mutated datagrams: the decoder never crashes, and never
// accepts a packet whose bytes were changed.
TEST(TeleopProtocol, FuzzDecoder) {
  std::mt19937_64 rng(1);
  PosePacket p;
  p.session = 1;
  p.position[0] = 0.02;
  unsigned char good[kPoseSize];
  encode(p, good);
  std::vector<unsigned char> buf(4096);
  long accepted_mutations = 0;
  for (int k = 0; k < 200000; ++k) {
    size_t n;
    bool mutated = false;
    if (k % 2 == 0) {
      n = rng() % 300;
      for (size_t i = 0; i < n; ++i) buf[i] = static_cast<unsigned char>(rng());
    } else {
      n = kPoseSize;
      std::memcpy(buf.data(), good, kPoseSize);
      const int flips = 1 + static_cast<int>(rng() % 3);
      for (int f = 0; f < flips; ++f) buf[rng() % kPoseSize] ^= static_cast<unsigned char>(1 + rng() % 255);
      mutated = std::memcmp(buf.data(), good, kPoseSize) != 0;
    }
    PosePacket q;
    const DecodeResult r = decode(buf.data(), n, q);
    if (mutated && r == DecodeResult::kOk) ++accepted_mutations;
  }
  EXPECT_EQ(accepted_mutations, 0);  // a random change passes CRC-32 with probability 2^-32
}
