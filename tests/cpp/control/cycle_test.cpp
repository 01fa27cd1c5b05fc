// The pure control cycle on a fake clock: watchdog, rate limits, refused
// commands, plant loss, FK convergence, IK failures and exceptions, each
// deterministic (no thread, no sleep).
#include "ctrkit/control/cycle.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "ctrkit/control/safety_flags.hpp"
#include "ctrkit/control/tip_load.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/robot_file.hpp"
#include "fakes.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

// snap2 joints (a, b) such that stable_cold(a) and unstable_warm(b) (solved warm
// from a's solution) hold: a stable measured state, then one the loop's warm
// solve lands on an unstable branch from. False when 500 random pairs hold none.
template <class StableCold, class UnstableWarm>
bool find_snap_pair(StableCold stable_cold, UnstableWarm unstable_warm, double* a, double* b) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int tries = 0; tries < 500; ++tries) {
    const double qa[4] = {0.0, (2 * U(rng) - 1) * M_PI, 0.05 * U(rng), -0.03 * U(rng)};
    const double qb[4] = {0.0, (2 * U(rng) - 1) * M_PI, 0.05 * U(rng), -0.03 * U(rng)};
    if (stable_cold(qa) && unstable_warm(qb)) {
      std::copy(qa, qa + 4, a);
      std::copy(qb, qb + 4, b);
      return true;
    }
  }
  return false;
}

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
  EXPECT_EQ(b.ik.last_budget.max_evaluations, 8);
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

// The exact model of the measured joints on an unstable branch (issue 12): a robot
// that snaps (tests/robots/snap2.yaml), measured first at a stable configuration,
// then at joints far away where Newton warm-started from the first solution
// converges to an unstable equilibrium (found by the same FK the loop uses). The
// cycle holds with kSafetyUnstable, runs no IK, gives no force, and says why.
TEST(ControlCycle, AMeasuredStateOnAnUnstableBranchHoldsWithItsFlag) {
  const Robot robot(
      load_robot_file(std::string(CTRKIT_ROBOTS_DIR) + "/../../../tests/robots/snap2.yaml").description);
  ASSERT_EQ(robot.num_joints(), 4);
  LoopSettings settings;
  // Find (a, b): a solved cold is stable; b solved warm from a's twists is unstable.
  FKSettings fs;
  fs.max_iterations = settings.fk_max_iterations;
  ForwardKinematics fk(robot, fs);
  double a[4] = {}, b[4] = {}, twist_a[kMaxTubes] = {};
  const bool found = find_snap_pair(
      [&](const double* q) {
        const FKResult& r = fk.solve(q);
        std::copy(r.twist, r.twist + kMaxTubes, twist_a);
        return r.converged && r.stable;
      },
      [&](const double* q) {
        const FKResult& r = fk.solve(q, twist_a);
        return r.converged && r.stability < 0.0;
      },
      a, b);
  ASSERT_TRUE(found) << "no warm start onto an unstable branch found";
  FakeIK ik;
  ControlCycle cycle(robot, ik, settings, PlantSettings());
  cycle.reset(a);
  CycleInputs in;
  in.plant.valid = true;
  for (int j = 0; j < 4; ++j) in.plant.q[j] = a[j];
  const FKResult tip_a = ForwardKinematics(robot).solve(a);
  in.time = 0.0;
  in.command.present = true;
  in.command.time = 0.0;
  for (int k = 0; k < 3; ++k) {
    in.command.p[k] = tip_a.position()[k];
    in.command.t[k] = tip_a.tangent()[k];
  }
  const CycleOutputs& first = cycle.step(in);
  EXPECT_EQ(first.safety & kSafetyUnstable, 0u);
  EXPECT_FALSE(first.actuator.hold);
  const int calls = ik.calls;
  EXPECT_EQ(calls, 1);
  // The plant now measures b: the cycle's warm FK lands on the unstable branch.
  for (int j = 0; j < 4; ++j) in.plant.q[j] = b[j];
  in.time = in.command.time = 1e-3;
  const CycleOutputs& second = cycle.step(in);
  EXPECT_EQ(second.safety & kSafetyUnstable, kSafetyUnstable);
  EXPECT_NE(second.safety & kSafetyFaults, 0u);  // a fault, like fk_not_converged
  EXPECT_TRUE(second.actuator.hold);
  EXPECT_EQ(ik.calls, calls);  // no IK on an unstable measured state
  for (double f : second.force) EXPECT_EQ(f, 0.0);
  // It says why: the flag's name and meaning (the one table).
  bool named = false;
  for (const SafetyFlagInfo& info : kSafetyFlags)
    if (info.bit == kSafetyUnstable) named = std::string(info.name) == "unstable" && std::string(info.meaning).find("unstable") != std::string::npos;
  EXPECT_TRUE(named);
}

// The same under a tip load (PlantSettings::load): the cycle's loaded model of the
// measured joints carries its own stability measure (the loaded equilibrium's,
// docs/loads.md), and one past a conjugate point holds with kSafetyUnstable too.
TEST(ControlCycle, AMeasuredStateOnAnUnstableLoadedBranchHoldsWithItsFlag) {
  const Robot robot(
      load_robot_file(std::string(CTRKIT_ROBOTS_DIR) + "/../../../tests/robots/snap2.yaml").description);
  LoopSettings settings;
  PlantSettings plant;
  plant.load.force = Vec3(0.0, 2e-3, 0.0);  // 2 mN sideways: a load, not one that changes which branch is stable
  // (a, b) as above, on the loop's own loaded model: a cold is stable, b warm from a is not.
  TipLoadModel model(robot, plant.load, [&] {
    LoadedFKSettings f;
    f.max_iterations = settings.fk_max_iterations;
    return f;
  }());
  double a[4] = {}, b[4] = {};
  const bool found = find_snap_pair(
      [&](const double* q) {
        const TipLoadModel::Result& r = model.solve(q, false);
        return r.converged && r.stability > 0.0;
      },
      [&](const double* q) {
        const TipLoadModel::Result& r = model.solve(q, true);
        return r.converged && r.stability < 0.0;
      },
      a, b);
  ASSERT_TRUE(found) << "no warm loaded solve onto an unstable branch found";
  FakeIK ik;
  ControlCycle cycle(robot, ik, settings, plant);
  cycle.reset(a);
  CycleInputs in;
  in.plant.valid = true;
  for (int j = 0; j < 4; ++j) in.plant.q[j] = a[j];
  const TipLoadModel::Result& tip_a = model.solve(a, false);
  in.command.present = true;
  for (int k = 0; k < 3; ++k) {
    in.command.p[k] = tip_a.tip->tip.p[k];
    in.command.t[k] = tip_a.tip->tip.R(k, 2);
  }
  const CycleOutputs& first = cycle.step(in);
  EXPECT_EQ(first.safety & kSafetyUnstable, 0u) << first.safety;
  const int calls = ik.calls;
  EXPECT_EQ(calls, 1);
  for (int j = 0; j < 4; ++j) in.plant.q[j] = b[j];
  in.time = in.command.time = 1e-3;
  const CycleOutputs& second = cycle.step(in);
  EXPECT_EQ(second.safety & kSafetyUnstable, kSafetyUnstable) << second.safety;
  EXPECT_TRUE(second.actuator.hold);
  EXPECT_EQ(ik.calls, calls);
  for (double f : second.force) EXPECT_EQ(f, 0.0);
}

// A fitted model claims nothing outside its domain (issue 12): an IK answer there is
// held with kSafetyOutOfDomain, never commanded; back inside, the cycle follows.
TEST(ControlCycle, AnAnswerOutsideTheFittedDomainIsHeldWithItsFlag) {
  Bench b;
  b.ik.use_answer = true;
  for (int j = 0; j < 5; ++j) b.ik.answer[j] = kQ0[j] + 0.01;
  b.ik.domain = false;
  const CycleOutputs& o = b.step(0.0, b.tip0, b.tan0);
  EXPECT_EQ(o.safety & kSafetyOutOfDomain, kSafetyOutOfDomain);
  EXPECT_TRUE(o.actuator.hold);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(o.actuator.q_desired[j], kQ0[j]) << j;  // the answer is not commanded
  for (double f : o.force) EXPECT_EQ(f, 0.0);
  b.ik.domain = true;
  const CycleOutputs& p = b.step(1e-3, b.tip0, b.tan0);
  EXPECT_EQ(p.safety & kSafetyOutOfDomain, 0u);
  EXPECT_FALSE(p.actuator.hold);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(p.actuator.q_desired[j], kQ0[j] + 0.01) << j;
}
