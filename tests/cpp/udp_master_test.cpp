// The network master's session rule on a fake clock. Regression of issue 9
// defect 5: a master restarting from sequence 1 was dropped as stale forever,
// and one spoofed packet with a huge sequence locked the real master out.
#include "ctrkit/udp_master.hpp"

#include <gtest/gtest.h>

using namespace ctrkit;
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
