// The pure control cycle on a fake clock: watchdog, rate limits, refused
// commands, plant loss, FK convergence, IK failures and exceptions, each
// deterministic (no thread, no sleep).
#include "ctrkit/control/cycle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "fakes.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

struct Bench {
  Robot robot = dupont2010();
  FakeIK ik;
  LoopSettings settings;
  std::unique_ptr<ControlCycle> cycle;
  CycleInputs in;
  Vec3 tip0, tan0;

  explicit Bench(LoopSettings s = {}) : settings(s) {
    cycle = std::make_unique<ControlCycle>(robot, ik, settings, PlantSettings());
    cycle->reset(kQ0);
    for (int j = 0; j < 5; ++j) in.plant.q[j] = kQ0[j];
    in.plant.valid = true;
    ForwardKinematics fk(robot);
    const FKResult& r = fk.solve(kQ0);
    tip0 = r.position();
    tan0 = r.tangent();
  }
  // A fresh command at the cycle's time.
  const CycleOutputs& step(double t, const Vec3& p, const Vec3& tan, bool fresh = true) {
    in.time = t;
    if (fresh) {
      in.command.present = true;
      in.command.time = t;
      for (int k = 0; k < 3; ++k) {
        in.command.p[k] = p[k];
        in.command.t[k] = tan[k];
      }
    }
    return cycle->step(in);
  }
};

}  // namespace

TEST(ControlCycle, HoldsUntilTheFirstCommandThenFollows) {
  Bench b;
  const CycleOutputs& o = b.cycle->step(b.in);
  EXPECT_EQ(o.safety, kSafetyStopped);
  EXPECT_TRUE(o.actuator.hold);
  EXPECT_EQ(b.ik.calls, 0);
  const CycleOutputs& o2 = b.step(0.001, b.tip0 + Vec3(1e-5, 0, 0), b.tan0);
  EXPECT_EQ(o2.safety, kSafetyOk);
  EXPECT_FALSE(o2.actuator.hold);
  EXPECT_EQ(b.ik.calls, 1);
  EXPECT_EQ(b.ik.last_budget.max_iterations, 8);
  EXPECT_NEAR((Vec3(o2.slave_p[0], o2.slave_p[1], o2.slave_p[2]) - b.tip0).norm(), 0.0, 1e-9);
  EXPECT_NEAR(o2.force[0], 200.0 * -1e-5, 1e-7);  // gain * (slave - master); FK to 1e-10 rad
}

TEST(ControlCycle, WatchdogTripsExactlyAfterItsTime) {
  Bench b;
  b.step(0.0, b.tip0, b.tan0);
  // No fresh command: the same one ages with the fake clock.
  for (int k = 1; k <= 60; ++k) {
    const double t = k * 1e-3;
    const CycleOutputs& o = b.step(t, b.tip0, b.tan0, false);
    if (t <= 0.05 + 1e-12) {
      EXPECT_EQ(o.safety & kSafetyWatchdog, 0u) << t;
    } else {
      EXPECT_EQ(o.safety & kSafetyWatchdog, kSafetyWatchdog) << t;
      EXPECT_EQ(o.force[0], 0.0);
      EXPECT_TRUE(o.actuator.hold);
    }
  }
}

TEST(ControlCycle, JumpsAreApproachedAtTheTipSpeedLimit) {
  Bench b;
  b.step(0.0, b.tip0, b.tan0);
  const Vec3 far = b.tip0 + Vec3(0.004, 0, 0);
  for (int k = 1; k <= 10; ++k) {
    const CycleOutputs& o = b.step(k * 1e-3, far, b.tan0);
    EXPECT_EQ(o.safety, kSafetyRateLimited);
    EXPECT_NEAR((b.ik.last_position - b.tip0).norm(), k * 0.2e-3, 1e-12);  // 0.2 m/s * 1 ms per cycle
  }
}

// Regression of issue 9 defect 4 at the cycle: after a valid command, one at
// (1e307, 0, 0) used to be rate-limited and followed, with force NaN. Now it is
// refused as implausible: held, flagged, force zero and finite.
TEST(ControlCycle, AnAbsurdCommandIsRefusedWithAFiniteForce) {
  Bench b;
  b.step(0.0, b.tip0, b.tan0);
  const int calls = b.ik.calls;
  const CycleOutputs& o = b.step(0.001, Vec3(1e307, 0, 0), b.tan0);
  EXPECT_EQ(o.safety, kSafetyBadCommand);
  EXPECT_EQ(b.ik.calls, calls);
  for (double f : o.force) EXPECT_EQ(f, 0.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(b.step(0.002, Vec3(nan, 0, 0), b.tan0).safety, kSafetyBadCommand);
  EXPECT_EQ(b.step(0.003, b.tip0, Vec3::Zero()).safety, kSafetyBadCommand);
}

TEST(ControlCycle, PlantLostOrNotFiniteHoldsWithoutActuation) {
  Bench b;
  b.step(0.0, b.tip0, b.tan0);
  b.in.plant.valid = false;
  const CycleOutputs& o = b.step(0.001, b.tip0, b.tan0);
  EXPECT_EQ(o.safety, kSafetyPlantLost);
  EXPECT_TRUE(o.actuator.hold);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(o.actuator.acceleration[j], 0.0);
  b.in.plant.valid = true;
  b.in.plant.v[2] = std::numeric_limits<double>::infinity();
  const CycleOutputs& o2 = b.step(0.002, b.tip0, b.tan0);
  EXPECT_EQ(o2.safety, kSafetyNotFinite);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(o2.actuator.acceleration[j], 0.0);
}

// Regression of issue 9 defect 7: the FK of the measured joints was not checked
// for convergence before the force feedback. With one Newton step allowed it
// cannot converge from a cold start: held, flagged, no force.
TEST(ControlCycle, UnconvergedSlaveTipHoldsAndGivesNoForce) {
  LoopSettings s;
  s.fk_max_iterations = 1;
  Bench b(s);
  const CycleOutputs& o = b.step(0.0, b.tip0 + Vec3(1e-4, 0, 0), b.tan0);
  EXPECT_EQ(o.safety & kSafetyFkNotConverged, kSafetyFkNotConverged);
  EXPECT_TRUE(o.actuator.hold);
  EXPECT_EQ(b.ik.calls, 0);
  for (double f : o.force) EXPECT_EQ(f, 0.0);
}

TEST(ControlCycle, IkFailuresAndExceptionsHold) {
  Bench b;
  b.step(0.0, b.tip0, b.tan0);
  b.ik.status = IKStatus::kInvalid;
  EXPECT_EQ(b.step(0.001, b.tip0, b.tan0).safety, kSafetyIkFailed);
  b.ik.status = IKStatus::kConverged;
  b.ik.use_answer = true;
  for (int j = 0; j < 5; ++j) b.ik.answer[j] = std::numeric_limits<double>::quiet_NaN();
  const CycleOutputs& o = b.step(0.002, b.tip0, b.tan0);
  EXPECT_EQ(o.safety, kSafetyIkFailed);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(o.actuator.q_desired[j], kQ0[j]);  // held, never NaN
  b.ik.use_answer = false;
  b.ik.error = 0.01;  // 10 mm off: out of the workspace
  EXPECT_EQ(b.step(0.003, b.tip0, b.tan0).safety, kSafetyWorkspace);
  b.ik.error = 0.0;
  b.ik.throws = true;
  const CycleOutputs& o3 = b.step(0.004, b.tip0, b.tan0);  // step() itself never throws
  EXPECT_EQ(o3.safety & kSafetyException, kSafetyException);
  EXPECT_TRUE(o3.actuator.hold);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(o3.actuator.acceleration[j], 0.0);
}

TEST(ControlCycle, ScriptedTrajectoryRunsOnTheFakeClockAndEnds) {
  Bench b;
  std::vector<double> p, t;
  for (int k = 0; k < 2; ++k) {
    for (int c = 0; c < 3; ++c) {
      p.push_back(b.tip0[c] + (c == 0 ? k * 1e-3 : 0.0));
      t.push_back(b.tan0[c]);
    }
  }
  b.cycle->set_trajectory(MasterTrajectory::waypoints({0.0, 0.5}, p, t, false));
  b.cycle->reset(kQ0);
  CycleInputs in = b.in;  // no mailbox command at all
  for (int k = 0; k <= 500; ++k) {
    in.time = k * 1e-3;
    const CycleOutputs& o = b.cycle->step(in);
    ASSERT_EQ(o.safety & ~kSafetyRateLimited, 0u) << k;
    EXPECT_FALSE(o.trajectory_done);
  }
  EXPECT_NEAR(b.ik.last_position.x(), b.tip0.x() + 1e-3, 1e-12);
  in.time = 0.501;
  EXPECT_TRUE(b.cycle->step(in).trajectory_done);
}

TEST(ControlCycle, SameInputsSameOutputs) {
  auto run = [](std::vector<double>& trace) {
    Bench b;
    for (int k = 0; k < 200; ++k) {
      const double t = k * 1e-3;
      const Vec3 p = b.tip0 + Vec3(2e-3 * std::sin(2 * M_PI * 2 * t), 0, 0);
      const CycleOutputs& o = b.step(t, p, b.tan0);
      for (int j = 0; j < 5; ++j) {
        b.in.plant.q[j] += 1e-3 * 1e-3 * o.actuator.acceleration[j];  // a crude plant, same both runs
        trace.push_back(o.actuator.acceleration[j]);
      }
      trace.push_back(o.force[0]);
    }
  };
  std::vector<double> a, b;
  run(a);
  run(b);
  EXPECT_EQ(a, b);
}
