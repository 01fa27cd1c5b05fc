// The joint PID (control/pid.hpp), by exact arithmetic and against the closed
// loop's final value: derivative on the measured velocity (no kick when the
// target jumps), symmetric saturation, anti-windup that still unwinds.
#include "ctrkit/control/pid.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "ctrkit/control/simulated_plant.hpp"

using namespace ctrkit;
using namespace ctrkit::control;

TEST(JointPid, ProportionalAndDerivativeOnTheMeasurementOnly) {
  JointPid pid;
  pid.configure(2.0, 0.0, 3.0, 1e9);
  EXPECT_DOUBLE_EQ(pid.update(1.0, 0.0, 1e-3), 2.0);
  // The target jumps (the error goes from 1 to 5 in one cycle): the output is
  // kp * 5, without the kd * 4 / dt = 12000 a derivative of the error would add.
  EXPECT_DOUBLE_EQ(pid.update(5.0, 0.0, 1e-3), 10.0);
  EXPECT_DOUBLE_EQ(pid.update(0.0, 1.0, 1e-3), -3.0);   // damping opposes the measured velocity
  EXPECT_DOUBLE_EQ(pid.update(0.0, -2.0, 1e-3), 6.0);
  EXPECT_DOUBLE_EQ(pid.integral(), (1.0 + 5.0) * 1e-3);  // the state integrates; ki = 0 weighs it by nothing
}

TEST(JointPid, SaturatesSymmetrically) {
  JointPid pid;
  pid.configure(10.0, 0.0, 0.0, 4.0);
  EXPECT_DOUBLE_EQ(pid.update(1.0, 0.0, 1e-3), 4.0);
  EXPECT_DOUBLE_EQ(pid.update(-1.0, 0.0, 1e-3), -4.0);
  EXPECT_DOUBLE_EQ(pid.update(0.3, 0.0, 1e-3), 3.0);
}

TEST(JointPid, TheIntegralHoldsWhileSaturatedAndUnwindsWhenTheErrorTurns) {
  JointPid pid;
  pid.configure(0.0, 1.0, 0.0, 1.0);  // pure integrator, output limit 1
  EXPECT_DOUBLE_EQ(pid.update(0.5, 0.0, 1.0), 0.0);  // output from the integral before this step
  EXPECT_DOUBLE_EQ(pid.integral(), 0.5);
  EXPECT_DOUBLE_EQ(pid.update(0.5, 0.0, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(pid.update(0.5, 0.0, 1.0), 1.0);  // exactly at the limit: not saturated
  EXPECT_DOUBLE_EQ(pid.integral(), 1.5);
  for (int k = 0; k < 100; ++k) EXPECT_DOUBLE_EQ(pid.update(0.5, 0.0, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(pid.integral(), 1.5);  // saturated in the error's direction: no wind-up
  EXPECT_DOUBLE_EQ(pid.update(-0.25, 0.0, 1.0), 1.0);  // still saturated, but the error unwinds it
  EXPECT_DOUBLE_EQ(pid.integral(), 1.25);
  // The same below the lower limit.
  pid.reset();
  EXPECT_EQ(pid.integral(), 0.0);
  pid.update(-0.75, 0.0, 1.0);
  pid.update(-0.75, 0.0, 1.0);
  EXPECT_DOUBLE_EQ(pid.integral(), -1.5);
  EXPECT_DOUBLE_EQ(pid.update(-0.75, 0.0, 1.0), -1.0);
  EXPECT_DOUBLE_EQ(pid.integral(), -1.5);
  EXPECT_DOUBLE_EQ(pid.update(0.5, 0.0, 1.0), -1.0);
  EXPECT_DOUBLE_EQ(pid.integral(), -1.0);
  // configure() starts afresh.
  pid.configure(0.0, 1.0, 0.0, 1.0);
  EXPECT_EQ(pid.integral(), 0.0);
}

// The shipped gains on a double integrator x'' = u + d with a constant
// disturbance d (gravity, friction): s^3 + kd s^2 + kp s + ki is stable (Routh:
// kd kp > ki), so by the final-value theorem the position error goes to 0 and
// ki * integral to -d. Semi-implicit Euler at the loop's 1 kHz.
TEST(JointPid, TheShippedGainsRemoveAConstantDisturbance) {
  const ActuatorSettings a;
  ASSERT_GT(a.kd * a.kp, a.ki);
  JointPid pid;
  pid.configure(a.kp, a.ki, a.kd, 1e9);
  const double dt = 1e-3, target = 0.3, d = -5.0;
  double x = 0.0, v = 0.0, peak = 0.0;
  for (int k = 0; k < 20000; ++k) {  // 20 s: the slowest pole, about -ki / kp = -1.4 /s, has decayed by e^-28
    const double u = pid.update(target - x, v, dt);
    v += (u + d) * dt;
    x += v * dt;
    peak = std::max(peak, x);
  }
  EXPECT_NEAR(x, target, 1e-9);
  EXPECT_NEAR(v, 0.0, 1e-9);
  EXPECT_NEAR(a.ki * pid.integral(), -d, 1e-6);
  EXPECT_LT(peak, target * 1.25);  // damping ratio 0.7 (with the integral): a small overshoot
}
