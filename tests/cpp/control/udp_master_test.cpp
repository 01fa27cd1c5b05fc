// The network master: its session rule on a fake clock (regression of issue 9
// defect 5: a master restarting from sequence 1 was dropped as stale forever,
// and one spoofed packet with a huge sequence locked the real master out), and
// the receiver on loopback: each kind of bad datagram counted, never applied,
// each good one answered with a feedback packet.
#include "ctrkit/control/udp_master.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>
#include <vector>

#include "fakes.hpp"
#include "ctrkit/control/teleop_protocol.hpp"
#include "../loopback_socket.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;
using V = SessionFilter::Verdict;

TEST(SessionFilter, ARestartedMasterReconnectsAfterTheTimeout) {
  SessionFilter f(0.2);
  EXPECT_EQ(f.check(111, 1, 0.000), V::kAdopt);
  for (std::uint32_t k = 2; k <= 1000; ++k) ASSERT_EQ(f.check(111, k, k * 1e-3), V::kAccept);
  // The master restarts: new session, sequence from 1. Refused while the old
  // session was heard within 200 ms, adopted after.
  EXPECT_EQ(f.check(222, 1, 1.100), V::kForeign);
  EXPECT_EQ(f.check(222, 2, 1.201), V::kAdopt);
  EXPECT_EQ(f.session(), 222u);
  EXPECT_EQ(f.check(222, 3, 1.202), V::kAccept);
  // The old session, should it come back, is now the stranger.
  EXPECT_EQ(f.check(111, 1001, 1.203), V::kForeign);
}

TEST(SessionFilter, ASpoofedPacketCannotLockTheMasterOut) {
  SessionFilter f(0.2);
  EXPECT_EQ(f.check(7, 10, 0.0), V::kAdopt);
  EXPECT_EQ(f.check(9, 0xFFFFFFF0u, 0.001), V::kForeign);  // another session: refused
  EXPECT_EQ(f.check(7, 0x7FFFFFF0u, 0.002), V::kStale);    // the right session, a jump beyond the window
  EXPECT_EQ(f.check(7, 11, 0.003), V::kAccept);             // the real master goes on
  EXPECT_EQ(f.check(7, 11, 0.004), V::kStale);              // duplicate
  EXPECT_EQ(f.check(7, 9, 0.005), V::kStale);               // late
  // The same session after a silence re-synchronises (a master that paused).
  EXPECT_EQ(f.check(7, 5, 1.0), V::kAccept);
  // Sequence wrap-around.
  SessionFilter g(0.2);
  g.check(3, 0xFFFFFFFEu, 0.0);
  EXPECT_EQ(g.check(3, 0xFFFFFFFFu, 0.001), V::kAccept);
  EXPECT_EQ(g.check(3, 0u, 0.002), V::kAccept);
  EXPECT_EQ(g.check(3, 1u, 0.003), V::kAccept);
}

namespace {

class Client {
 public:
  explicit Client(int port) : socket_(port) {}
  void send(const unsigned char* p, std::size_t n) {
    ASSERT_EQ(socket_.send(p, n), static_cast<ssize_t>(n));
  }
  void send(const teleop::PosePacket& m) {
    unsigned char buf[teleop::kPoseSize];
    teleop::encode(m, buf);
    send(buf, sizeof buf);
  }
  // Feedback packets that arrived (waits up to `ms` for each).
  std::vector<teleop::FeedbackPacket> answers(std::size_t want, int ms) {
    std::vector<teleop::FeedbackPacket> out;
    while (out.size() < want) {
      unsigned char buf[256];
      const ssize_t n = socket_.receive(buf, sizeof buf, ms);
      if (n < 0) break;
      teleop::FeedbackPacket f;
      if (teleop::decode(buf, static_cast<std::size_t>(n), f) == teleop::DecodeResult::kOk) out.push_back(f);
    }
    return out;
  }

 private:
  LoopbackSocket socket_;
};

teleop::PosePacket pose(std::uint32_t session, std::uint32_t sequence, const Vec3& p) {
  teleop::PosePacket m;
  m.session = session;
  m.sequence = sequence;
  m.timestamp_ns = 1000u + sequence;
  for (int k = 0; k < 3; ++k) m.position[k] = p[k];
  return m;
}

}  // namespace

TEST(UdpMaster, CountsEveryBadDatagramAndAnswersTheGoodOnes) {
  Robot robot = dupont2010();
  LoopSettings quiet;
  quiet.request_realtime = false;
  FakeIK ik;
  FakePlant plant(5);
  ControlLoop loop(robot, ik, plant, quiet);
  // A long session timeout: a stranger stays foreign however slowly the packets come.
  UdpMaster master(loop, "127.0.0.1", 0, false, 30.0);
  ASSERT_GT(master.port(), 0);
  master.start();
  Client c(master.port());
  const Vec3 p(0.01, 0.02, 0.2);
  c.send(pose(77, 1, p));                                 // adopted
  c.send(pose(77, 2, p));                                 // accepted
  c.send(pose(77, 2, p));                                 // duplicate: stale
  c.send(pose(88, 100, p));                               // another session: foreign
  teleop::PosePacket clutch = pose(77, 3, p);
  clutch.flags = 1;
  c.send(clutch);                                         // clutch: answered, not applied
  teleop::PosePacket nan = pose(77, 4, p);
  nan.position[1] = std::numeric_limits<double>::quiet_NaN();
  c.send(nan);                                            // not finite
  unsigned char buf[teleop::kPoseSize];
  teleop::encode(pose(77, 5, p), buf);
  buf[30] ^= 0x40;
  c.send(buf, sizeof buf);                                // corrupted (checksum)
  c.send(buf, 10);                                        // too short: malformed
  std::vector<unsigned char> big(1500, 0);
  c.send(big.data(), big.size());                         // oversized: malformed
  teleop::encode(pose(0, 6, p), buf);
  c.send(buf, sizeof buf);                                // no session: malformed
  c.send(pose(77, 7, p));                                 // accepted
  const std::vector<teleop::FeedbackPacket> fb = c.answers(4, 10000);
  master.stop();
  const UdpMasterStats s = master.stats();
  EXPECT_EQ(s.received, 11u);
  EXPECT_EQ(s.sessions, 1u);
  EXPECT_EQ(s.accepted, 3u);  // sequences 1, 2 and 7
  EXPECT_EQ(s.stale, 1u);
  EXPECT_EQ(s.foreign_session, 1u);
  EXPECT_EQ(s.clutched, 1u);
  EXPECT_EQ(s.not_finite, 1u);
  EXPECT_EQ(s.corrupted, 1u);
  EXPECT_EQ(s.malformed, 3u);
  EXPECT_EQ(s.feedback_sent, 4u);  // accepted and clutched packets are answered
  ASSERT_EQ(fb.size(), 4u);
  const std::uint32_t sequences[4] = {1, 2, 3, 7};
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(fb[k].session, 77u);
    EXPECT_EQ(fb[k].sequence, sequences[k]);
    EXPECT_EQ(fb[k].timestamp_ns, 1000u + sequences[k]);  // echoed: the master measures its round trip
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(std::isfinite(fb[k].force[i]) && std::isfinite(fb[k].slave_position[i]));
  }
}

TEST(UdpMaster, ListensOnLoopbackOnlyUnlessToldOtherwise) {
  Robot robot = dupont2010();
  FakeIK ik;
  FakePlant plant(5);
  ControlLoop loop(robot, ik, plant);
  EXPECT_THROW(UdpMaster(loop, "0.0.0.0", 0), std::invalid_argument);
  EXPECT_THROW(UdpMaster(loop, "192.168.1.10", 0), std::invalid_argument);
  EXPECT_THROW(UdpMaster(loop, "localhost", 0), std::invalid_argument);  // an IPv4 address, not a name
  EXPECT_THROW(UdpMaster(loop, "127.0.0.1", 70000), std::invalid_argument);
  EXPECT_THROW(UdpMaster(loop, "127.0.0.1", 0, false, 0.0), std::invalid_argument);
  EXPECT_THROW(UdpMaster(loop, "127.0.0.1", 0, false, std::numeric_limits<double>::infinity()),
               std::invalid_argument);
  UdpMaster any(loop, "0.0.0.0", 0, true);  // explicitly allowed
  EXPECT_GT(any.port(), 0);
  UdpMaster taken_port_owner(loop, "127.0.0.1", 0);
  EXPECT_THROW(UdpMaster(loop, "127.0.0.1", taken_port_owner.port()), std::runtime_error);
}
