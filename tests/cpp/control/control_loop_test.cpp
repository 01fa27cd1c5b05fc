// The loop on its real-time thread: a few smoke tests, tolerant of a loaded
// 2-core machine (no timing is asserted; they check what happens, not when).
#include "ctrkit/control/control_loop.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "fakes.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;
using namespace std::chrono_literals;

namespace {
LoopSettings quiet() {
  LoopSettings s;
  s.request_realtime = false;
  s.watchdog_s = 0.5;  // a loaded machine may pause the writers
  return s;
}
Vec3 home_tip(const Robot& r) {
  ForwardKinematics fk(r);
  return fk.solve(kQ0).position();
}
}  // namespace

// Regression of issue 9 defect 7: an exception in the loop thread ended it
// silently with running() still true. Now the loop flags it, holds and stops.
TEST(ControlLoop, AnExceptionStopsTheLoopVisibly) {
  Robot robot = dupont2010();
  FakeIK ik;
  FakePlant plant(5);
  FakePlant* fake = &plant;
  ControlLoop loop(robot, ik, plant, quiet());
  loop.start(kQ0);
  EXPECT_TRUE(loop.running());
  while (loop.cycles() < 5) std::this_thread::sleep_for(1ms);
  fake->throw_on_read = true;
  for (int k = 0; k < 5000 && loop.running(); ++k) std::this_thread::sleep_for(1ms);
  EXPECT_FALSE(loop.running());
  EXPECT_EQ(loop.fault(), kSafetyException);
  EXPECT_NE(loop.fault_message().find("fake plant: read failed"), std::string::npos) << loop.fault_message();
  double f[3], sp[3];
  std::uint32_t safety = 0;
  loop.feedback(f, sp, safety);
  EXPECT_EQ(safety & kSafetyException, kSafetyException);
  EXPECT_TRUE(fake->last.hold);  // the last command written held
  loop.stop();
  // A new start clears the fault.
  fake->throw_on_read = false;
  loop.start(kQ0);
  EXPECT_EQ(loop.fault(), 0u);
  loop.stop();
}

// Two writers of the command mailbox (as the UDP receiver and the viewer) and
// two drainers, for a while: the loop keeps cycling, stop() returns, and every
// command the loop saw is whole (each writer writes x = y/1000 = z - tip_z
// with its own signature). A ThreadSanitizer target.
TEST(ControlLoop, TwoWritersAndTwoDrainersNeitherHangNorTear) {
  Robot robot = dupont2010();
  FakeIK ik;
  FakePlant plant(5);
  ControlLoop loop(robot, ik, plant, quiet());
  const Vec3 tip = home_tip(robot);
  loop.start(kQ0);
  std::atomic<bool> stop{false};
  auto writer = [&](double sign) {
    long k = 0;
    while (!stop.load()) {
      const double a = sign * 1e-6 * static_cast<double>(++k % 1000);
      const double p[3] = {tip.x() + a, tip.y() + 1000 * a, tip.z() + a}, t[3] = {0, 0, 1};
      loop.command(p, t);
    }
  };
  std::atomic<long> records{0}, torn{0};
  auto drainer = [&] {
    std::vector<Telemetry> buf(128);
    while (!stop.load()) {
      const std::size_t n = loop.drain(buf.data(), buf.size());
      for (std::size_t k = 0; k < n; ++k) {
        const Telemetry& r = buf[k];
        if (r.safety & kSafetyStopped) continue;
        const double a = r.master_p[0] - tip.x();
        if (std::abs(r.master_p[1] - tip.y() - 1000 * a) > 1e-9 || std::abs(r.master_p[2] - tip.z() - a) > 1e-12)
          torn.fetch_add(1);
      }
      records.fetch_add(static_cast<long>(n));
      std::this_thread::sleep_for(2ms);
    }
  };
  std::thread w1(writer, 1.0), w2(writer, -1.0), d1(drainer), d2(drainer);
  const auto until = std::chrono::steady_clock::now() + 1500ms;
  std::uint64_t last = 0;
  while (std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(100ms);
    last = loop.cycles();
  }
  stop.store(true);
  w1.join();
  w2.join();
  d1.join();
  d2.join();
  loop.stop();  // returns: the loop thread was never stuck
  EXPECT_FALSE(loop.running());
  EXPECT_GT(last, 100u);
  EXPECT_GT(records.load(), 100);
  EXPECT_EQ(torn.load(), 0);
  std::printf("cycles %llu, records %ld, mailbox busy %llu\n", static_cast<unsigned long long>(loop.cycles()),
              records.load(), static_cast<unsigned long long>(loop.mailbox_busy()));
}

TEST(ControlLoop, StartsAndStopsRepeatedlyAndRefusesChangesWhileRunning) {
  Robot robot = dupont2010();
  FakeIK ik;
  FakePlant plant(5);
  ControlLoop loop(robot, ik, plant, quiet());
  for (int k = 0; k < 20; ++k) {
    loop.start(kQ0);
    EXPECT_TRUE(loop.running());
    EXPECT_THROW(loop.set_trajectory(MasterTrajectory()), std::logic_error);
    EXPECT_THROW(loop.start(kQ0), std::logic_error);
    loop.stop();
    EXPECT_FALSE(loop.running());
  }
  loop.stop();
  const double outside[5] = {0, 0, 0, 0.5, -0.05};
  EXPECT_THROW(loop.start(outside), std::invalid_argument);
}
