// The loop's IK stage on its own (command_follower.hpp): the clock-free
// simulation a planner runs is the cycle's step 4 exactly, runs continue where the
// last ended, and a fork repeats the same next cycles.
#include "ctrkit/control/command_follower.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ctrkit/control/cycle.hpp"
#include "ctrkit/control/safety_flags.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "fakes.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

// Commands along a small circle-ish path around dupont2010's tip at kQ0.
std::vector<double> wiggle(const Robot& robot, int n) {
  ForwardKinematics fk(robot);
  const FKResult& r0 = fk.solve(kQ0);
  const Vec3 tip0 = r0.position(), tan0 = r0.tangent();
  std::vector<double> c(6 * static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double t = 1e-3 * k;
    const Vec3 p = tip0 + Vec3(2e-3 * std::sin(2 * M_PI * 2 * t), 2e-3 * t, 0);
    for (int i = 0; i < 3; ++i) {
      c[6 * static_cast<size_t>(k) + i] = p[i];
      c[6 * static_cast<size_t>(k) + 3 + i] = tan0[i];
    }
  }
  return c;
}

}  // namespace

// The bead task's planner simulates the loop's IK stage with simulate_following
// (CommandFollower, the same code as step 4 of the cycle): without a clock it must
// give the loop's desired joints and targets exactly, cycle by cycle, through rate
// limits (a 20 mm jump), holds (a command 300 mm aside, approached at the tip speed
// limit until the IK falls 2 mm behind) and plain following, with the exact IK.
// The plant is measured where the loop commanded it.
TEST(CommandFollower, SimulateFollowingIsTheCyclesIkStage) {
  const Robot robot = dupont2010();
  LoopSettings s;
  s.ik_budget.max_microseconds = 0.0;  // no clock: the loop's IK stops at its evaluation budget only
  ExactCycleIK loop_ik(robot);
  ControlCycle cycle(robot, loop_ik, s, PlantSettings());
  cycle.reset(kQ0);
  ForwardKinematics fk(robot);
  const FKResult& r0 = fk.solve(kQ0);
  const Vec3 tip0 = r0.position(), tan0 = r0.tangent();
  const int n = 900;
  std::vector<double> commands(6 * static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double t = 1e-3 * k;
    Vec3 p = tip0 + Vec3(2e-3 * std::sin(2 * M_PI * 2 * t), 1e-3 * t, 0);
    if (k >= 100 && k < 250) p += Vec3(0.02, 0, 0);   // a jump: rate-limited
    if (k >= 300 && k < 800) p += Vec3(0.3, 0, 0);    // beyond the tip's reach: held
    for (int c = 0; c < 3; ++c) {
      commands[6 * static_cast<size_t>(k) + c] = p[c];
      commands[6 * static_cast<size_t>(k) + 3 + c] = tan0[c];
    }
  }
  CycleInputs in;
  in.plant.valid = true;
  for (int j = 0; j < 5; ++j) in.plant.q[j] = kQ0[j];
  std::vector<Telemetry> loop(static_cast<size_t>(n));
  std::uint32_t seen = 0;
  for (int k = 0; k < n; ++k) {
    in.time = 1e-3 * k;
    in.command.present = true;
    in.command.time = in.time;
    for (int c = 0; c < 3; ++c) {
      in.command.p[c] = commands[6 * static_cast<size_t>(k) + c];
      in.command.t[c] = commands[6 * static_cast<size_t>(k) + 3 + c];
    }
    const CycleOutputs& o = cycle.step(in);
    loop[static_cast<size_t>(k)] = o.record;
    seen |= o.safety;
    for (int j = 0; j < 5; ++j) in.plant.q[j] = o.actuator.q_desired[j];
  }
  EXPECT_TRUE(seen & kSafetyRateLimited);
  EXPECT_TRUE(seen & kSafetyWorkspace);
  ExactCycleIK sim_ik(robot);
  std::vector<FollowRecord> sim(static_cast<size_t>(n));
  const std::vector<int> budget(static_cast<size_t>(n), s.ik_budget.max_evaluations);
  simulate_following(robot, sim_ik, s, budget.data(), commands.data(), static_cast<size_t>(n), kQ0, sim.data());
  for (int k = 0; k < n; ++k) {
    const Telemetry& a = loop[static_cast<size_t>(k)];
    const FollowRecord& b = sim[static_cast<size_t>(k)];
    for (int j = 0; j < 5; ++j) ASSERT_EQ(a.q_desired[j], b.q_desired[j]) << "cycle " << k << " joint " << j;
    for (int c = 0; c < 3; ++c) ASSERT_EQ(a.target_p[c], b.target_p[c]) << "cycle " << k;
    ASSERT_EQ(a.safety & (kSafetyRateLimited | kSafetyWorkspace | kSafetyIkFailed), b.safety) << "cycle " << k;
    ASSERT_EQ(a.ik_iterations, b.iterations) << "cycle " << k;
  }
}

TEST(CommandFollower, RunsContinueWhereTheLastEndedAndAForkRepeatsThem) {
  const Robot robot = dupont2010();
  const LoopSettings s;
  const int n = 400;
  const std::vector<double> c = wiggle(robot, n);
  const std::vector<int> budget(static_cast<size_t>(n), 6);
  FollowerSimulation whole(robot, s, kQ0), halves(robot, s, kQ0);
  std::vector<FollowRecord> a(static_cast<size_t>(n)), b(static_cast<size_t>(n));
  whole.run(budget.data(), c.data(), static_cast<size_t>(n), a.data());
  halves.run(budget.data(), c.data(), static_cast<size_t>(n / 2), b.data());
  FollowerSimulation fork(halves);
  std::vector<FollowRecord> from_fork(static_cast<size_t>(n / 2));
  fork.run(budget.data(), c.data() + 6 * (n / 2), static_cast<size_t>(n / 2), from_fork.data());
  halves.run(budget.data(), c.data() + 6 * (n / 2), static_cast<size_t>(n / 2), b.data() + n / 2);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < 5; ++j) ASSERT_EQ(a[static_cast<size_t>(k)].q_desired[j], b[static_cast<size_t>(k)].q_desired[j]) << k;
  for (int k = 0; k < n / 2; ++k)
    for (int j = 0; j < 5; ++j)
      ASSERT_EQ(from_fork[static_cast<size_t>(k)].q_desired[j], b[static_cast<size_t>(n / 2 + k)].q_desired[j]) << k;
  ASSERT_NE(whole.twist(), nullptr);  // the exact IK's branch, for the next move's waypoints
}

TEST(CommandFollower, ABudgetOutOfRangeIsRefusedBeforeAnyCycle) {
  const Robot robot = dupont2010();
  FollowerSimulation sim(robot, LoopSettings(), kQ0);
  const std::vector<double> c = wiggle(robot, 2);
  const int bad[2] = {4, 0};
  FollowRecord out[2];
  EXPECT_THROW(sim.run(bad, c.data(), 2, out), std::invalid_argument);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(sim.q_desired()[j], kQ0[j]);
}
