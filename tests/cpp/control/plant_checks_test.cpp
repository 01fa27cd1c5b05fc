// The checks on every measurement (plant_checks.hpp): an honest simulated plant
// never trips them, each lie trips its own flag at once (range, absurd velocity)
// or within its window (inconsistent velocity, following error), flags stay
// latched until reset, and in a cycle a lie holds with zero acceleration.
#include "ctrkit/control/plant_checks.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "ctrkit/control/cycle.hpp"
#include "ctrkit/control/pid.hpp"
#include "ctrkit/control/safety_flags.hpp"
#include "fakes.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

constexpr double kDt = 1e-3;

// The simulated joints driven by the default PIDs toward a target that sweeps every
// joint through most of its range at the plant's limits; `lie` may change what is
// reported. Returns the flags latched after `seconds`, and the first cycle they were.
template <class Lie>
std::uint32_t run(const Robot& robot, double seconds, Lie lie, int* first_cycle = nullptr, double start = 0.0) {
  const LoopSettings loop;
  const PlantSettings plant;
  PlantChecks checks(robot, loop, plant);
  SimulatedJoints joints(robot, plant);
  joints.reset(kQ0);
  JointPid pid[5];
  for (int j = 0; j < 5; ++j) {
    const ActuatorSettings& a = plant.joint(robot, j);
    pid[j].configure(a.kp, a.ki, a.kd, a.max_acceleration);
  }
  const int n = static_cast<int>(seconds / kDt);
  for (int k = 0; k < n; ++k) {
    const double t = k * kDt;
    double target[5];
    for (int j = 0; j < 5; ++j) target[j] = kQ0[j];
    target[0] += 1.0 * std::sin(2 * M_PI * 0.5 * t);   // rad
    target[1] += 1.2 * std::sin(2 * M_PI * 0.7 * t);
    target[3] += 0.015 * std::sin(2 * M_PI * 0.4 * t);  // m, within l1's [0, 50] mm
    target[4] += 0.012 * std::sin(2 * M_PI * 0.6 * t);  // within l3's [-75, -18] mm
    PlantState m;
    joints.measured(m.q);
    for (int j = 0; j < 5; ++j) m.v[j] = joints.velocity()[j];
    m.valid = true;
    m.sample_time_s = t;
    if (t >= start) lie(t, m, target);
    const std::uint32_t flags = checks.check(t, m, target);
    if (flags != 0 && first_cycle != nullptr && *first_cycle < 0) *first_cycle = k;
    double a[5];
    for (int j = 0; j < 5; ++j) a[j] = pid[j].update(target[j] - m.q[j], m.v[j], kDt);
    joints.step(a, kDt);
  }
  return checks.latched();
}

}  // namespace

TEST(PlantChecks, AnHonestPlantNeverTripsThem) {
  const Robot robot = dupont2010();
  EXPECT_EQ(run(robot, 6.0, [](double, PlantState&, double*) {}), 0u);
}

TEST(PlantChecks, AnHonestPlantCommandedInStepsNeverTripsThem) {
  // A command that jumps away (the IK's first step toward a new target) is followed
  // within the window: not a stuck driver, though the measured joints are still at
  // first while the error is far beyond its bound.
  const Robot robot = dupont2010();
  EXPECT_EQ(run(robot, 4.0, [](double t, PlantState&, double* target) {
              const double step = std::floor(t / 0.5);
              for (int j = 0; j < 5; ++j) target[j] = kQ0[j];
              target[1] += 0.04 * std::fmod(step, 3.0);   // rad
              target[4] += 0.002 * std::fmod(step, 2.0);  // m
            }),
            0u);
}

TEST(PlantChecks, JointsBeyondTheLimitsTripAtOnceAndStayLatched) {
  const Robot robot = dupont2010();
  int first = -1;
  // From 1 s the driver reports l3 = +0.154 m (limits [-0.075, -0.018]).
  const std::uint32_t flags = run(
      robot, 1.5, [](double t, PlantState& m, double*) { if (t < 1.2) m.q[4] = 0.154; }, &first, 1.0);
  EXPECT_TRUE(flags & kSafetyJointRange);  // the jump there contradicts the velocities too
  EXPECT_EQ(first, 1000);
  // Within the tolerance is no lie (an encoder count past a stop); beyond it is.
  PlantChecks checks(robot, LoopSettings(), PlantSettings());
  PlantState m;
  for (int j = 0; j < 5; ++j) m.q[j] = kQ0[j];
  m.q[4] = -0.018 + 0.4e-3;
  EXPECT_EQ(checks.check(0.0, m, m.q), 0u);
  m.q[4] = -0.018 + 0.6e-3;
  EXPECT_EQ(checks.check(1e-3, m, m.q), kSafetyJointRange);
  EXPECT_EQ(checks.tripped_joint(), 4);
  EXPECT_DOUBLE_EQ(checks.tripped_value(), m.q[4]);
}

TEST(PlantChecks, ACoupledLimitBrokenIsOutOfRange) {
  const Robot robot(shipped_robot("niti6"));
  PlantChecks checks(robot, LoopSettings(), PlantSettings());
  PlantState m;
  for (int j = 0; j < 6; ++j) m.q[j] = kNiti6BeyondSpacing[j];  // each joint within its limits
  m.valid = true;
  EXPECT_EQ(checks.check(0.0, m, m.q), kSafetyJointRange);
  EXPECT_LT(checks.tripped_joint(), 0);  // a coupled limit, not a joint
}

TEST(PlantChecks, AbsurdVelocitiesTripAtOnceAndContradictedOnesWithinTheirWindow) {
  const Robot robot = dupont2010();
  int first = -1;
  EXPECT_TRUE(run(robot, 1.1, [](double, PlantState& m, double*) { m.v[0] = 1e12; }, &first, 1.0) & kSafetyVelocity);
  EXPECT_EQ(first, 1000);
  // Velocities reported as zero while the joints sweep: the positions contradict them.
  first = -1;
  EXPECT_TRUE(run(robot, 1.2, [](double, PlantState& m, double*) {
                for (int j = 0; j < 5; ++j) m.v[j] = 0.0;
              }, &first, 1.0) &
              kSafetyVelocity);
  EXPECT_GE(first, 1000);
  EXPECT_LE(first, 1000 + 2 * 20);  // within two windows
}

TEST(PlantChecks, AStuckDriverTripsTheFollowingErrorWithinFiftyMilliseconds) {
  const Robot robot = dupont2010();
  int first = -1;
  double held[5] = {};
  bool stuck = false;
  const std::uint32_t flags = run(
      robot, 1.5,
      [&](double, PlantState& m, double*) {
        if (!stuck) {
          for (int j = 0; j < 5; ++j) held[j] = m.q[j];
          stuck = true;
        }
        for (int j = 0; j < 5; ++j) {
          m.q[j] = held[j];
          m.v[j] = 0.0;
        }
      },
      &first, 1.0);
  EXPECT_TRUE(flags & kSafetyFollowingError);
  EXPECT_GE(first, 1000);
  EXPECT_LE(first, 1050);
}

TEST(PlantChecks, AJointTurningAroundFarFromItsCommandIsNotStuck) {
  // An honest servo whose integrator has wound up turns around slowly, 15-35 mrad
  // from its command: within two counts of one place for the whole window, yet
  // reporting the speed it passes through. A driver reporting that place and
  // no speed is stuck.
  const Robot robot = dupont2010();
  for (const bool lie : {false, true}) {
    PlantChecks checks(robot, LoopSettings(), PlantSettings());
    const double a = 1.0;  // rad/s^2
    std::uint32_t flags = 0;
    for (int k = 0; k <= 100; ++k) {
      const double t = k * kDt, s = t - 0.05;
      PlantState m;
      for (int j = 0; j < 5; ++j) m.q[j] = kQ0[j];
      m.q[2] += lie ? 0.0 : 0.5 * a * s * s;
      m.v[2] = lie ? 0.0 : a * s;
      m.valid = m.fresh = true;
      m.sample_time_s = t;
      double command[5];
      for (int j = 0; j < 5; ++j) command[j] = m.q[j];
      command[2] = kQ0[2] - 0.035 + 0.2 * t;
      flags = checks.check(t, m, command);
    }
    EXPECT_EQ(flags, lie ? kSafetyFollowingError : 0u) << "lie " << lie;
  }
}

TEST(PlantChecks, AJointHeldAtItsStopIsNotStuck) {
  // l1 pinned at its lower stop (0) by a wound-up integrator while its command
  // creeps away 0.4 mm inside: the stop holds it, not a stuck driver. The same
  // joint held 1 mm inside the range is stuck.
  const Robot robot = dupont2010();
  for (const double at : {0.0, 0.001}) {
    PlantChecks checks(robot, LoopSettings(), PlantSettings());
    std::uint32_t flags = 0;
    for (int k = 0; k <= 100; ++k) {
      const double t = k * kDt;
      PlantState m;
      for (int j = 0; j < 5; ++j) m.q[j] = kQ0[j];
      m.q[3] = at;
      m.valid = m.fresh = true;
      m.sample_time_s = t;
      double command[5];
      for (int j = 0; j < 5; ++j) command[j] = m.q[j];
      command[3] = at + 0.0004 + 0.01 * t;
      flags = checks.check(t, m, command);
    }
    EXPECT_EQ(flags, at == 0.0 ? 0u : kSafetyFollowingError) << "at " << at;
  }
}

TEST(PlantChecks, TheFirstCycleThatTripsLatchesItsFlagsAndLaterOnesAddNone) {
  const Robot robot = dupont2010();
  PlantChecks checks(robot, LoopSettings(), PlantSettings());
  PlantState m;
  for (int j = 0; j < 5; ++j) m.q[j] = kQ0[j];
  m.valid = true;
  m.q[4] = 0.154;  // out of range
  EXPECT_EQ(checks.check(0.0, m, kQ0), kSafetyJointRange);
  EXPECT_EQ(checks.tripped_joint(), 4);
  m.q[4] = kQ0[4];
  m.v[0] = 1e12;  // an absurd velocity after the robot holds: not a new cause
  EXPECT_EQ(checks.check(1e-3, m, kQ0), kSafetyJointRange);
  EXPECT_EQ(checks.tripped_joint(), 4);
}

TEST(PlantChecks, ACycleHoldsALieWithZeroAccelerationAndReportsIt) {
  const Robot robot = dupont2010();
  FakeIK ik;
  ControlCycle cycle(robot, ik, LoopSettings(), PlantSettings());
  cycle.reset(kQ0);
  CycleInputs in;
  in.plant.valid = true;
  for (int j = 0; j < 5; ++j) in.plant.q[j] = kQ0[j];
  in.plant.q[4] = 0.154;
  const CycleOutputs& out = cycle.step(in);
  EXPECT_TRUE(out.safety & kSafetyJointRange);
  EXPECT_TRUE(out.actuator.hold);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(out.actuator.acceleration[j], 0.0) << j;
  EXPECT_EQ(out.record.q_measured[4], 0.154);  // the lie is recorded as it came
  // Latched: an honest measurement next does not release it; a reset does.
  in.plant.q[4] = kQ0[4];
  in.time = 1e-3;
  EXPECT_TRUE(cycle.step(in).safety & kSafetyJointRange);
  cycle.reset(kQ0);
  EXPECT_EQ(cycle.step(in).safety & kSafetyPlantFaults, 0u);
}
