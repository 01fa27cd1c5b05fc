// The simulated robot (control/simulated_plant.hpp) against the closed forms of
// its discrete dynamics: constant acceleration, viscous friction (the recursion
// v_{k+1} = (1 - c dt) v_k + a dt), the velocity and acceleration limits, the
// hard stops (of each joint, and between carriages), the encoder's quantization, non-finite commands, and the checks
// of the settings naming the field.
#include "ctrkit/control/simulated_plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "../comma_locale.hpp"
#include "../test_robots.hpp"
#include "../error_message.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

constexpr double kDt = 1e-3;
// dupont2010: joints theta1..theta3 (rotations), l1 in [0, 0.05], l3 in [-0.075, -0.018] (m).
constexpr double kMid[5] = {0.0, 0.0, 0.0, 0.025, -0.05};

PlantSettings frictionless() {
  PlantSettings s;
  for (ActuatorSettings* a : {&s.rotation, &s.translation}) {
    a->viscous = 0.0;
    a->coulomb = 0.0;
    a->encoder_resolution = 0.0;
  }
  return s;
}

}  // namespace

TEST(SimulatedJoints, ConstantAccelerationFollowsTheDiscreteClosedForm) {
  Robot robot = dupont2010();
  SimulatedJoints j(robot, frictionless());
  j.reset(kMid);
  const double a[5] = {2.0, -3.0, 0.5, 0.1, -0.2};
  const int n = 200;
  for (int k = 0; k < n; ++k) j.step(a, kDt);
  for (int i = 0; i < 5; ++i) {
    // v_n = a n dt; x_n = x_0 + a dt^2 n (n + 1) / 2 (semi-implicit Euler)
    EXPECT_NEAR(j.velocity()[i], a[i] * n * kDt, 1e-12) << i;
    EXPECT_NEAR(j.position()[i], kMid[i] + a[i] * kDt * kDt * n * (n + 1) / 2.0, 1e-12) << i;
  }
}

TEST(SimulatedJoints, ViscousFrictionGivesTheTerminalVelocity) {
  Robot robot = dupont2010();
  PlantSettings s = frictionless();
  s.rotation.viscous = 4.0;
  SimulatedJoints j(robot, s);
  j.reset(kMid);
  const double a[5] = {2.0, 0, 0, 0, 0};
  const double c = 4.0, r = 1.0 - c * kDt;
  for (int k = 1; k <= 3000; ++k) {
    j.step(a, kDt);
    if (k % 500 == 0) EXPECT_NEAR(j.velocity()[0], a[0] / c * (1.0 - std::pow(r, k)), 1e-12) << k;
  }
  EXPECT_NEAR(j.velocity()[0], a[0] / c, 1e-5);  // terminal velocity a / c
}

TEST(SimulatedJoints, CoulombFrictionStopsACoastingJointWithoutReversingIt) {
  Robot robot = dupont2010();
  PlantSettings s = frictionless();
  s.rotation.coulomb = 5.0;
  s.rotation.max_velocity = 100.0;
  SimulatedJoints j(robot, s);
  j.reset(kMid);
  const double push[5] = {105.0, 0, 0, 0, 0}, none[5] = {};
  // The first step starts at rest (no friction yet), the other 99 have 105 - 5.
  for (int k = 0; k < 100; ++k) j.step(push, kDt);
  EXPECT_NEAR(j.velocity()[0], 105.0 * kDt + 99 * 100.0 * kDt, 1e-9);
  double previous = j.velocity()[0];
  for (int k = 0; k < 3000; ++k) {
    j.step(none, kDt);
    EXPECT_LE(std::fabs(j.velocity()[0]), previous + 1e-15);  // never speeds up
    previous = std::fabs(j.velocity()[0]);
  }
  // Decelerates at 5 rad/s^2: stopped after 2 s, to within one step's chatter.
  // (Rotations of dupont2010 have no limits: no hard stop did this.)
  EXPECT_LE(std::fabs(j.velocity()[0]), 5.0 * kDt + 1e-9);
}

TEST(SimulatedJoints, AccelerationAndVelocityLimits) {
  Robot robot = dupont2010();
  PlantSettings s = frictionless();
  s.rotation.max_acceleration = 50.0;
  s.rotation.max_velocity = 0.2;
  SimulatedJoints j(robot, s);
  j.reset(kMid);
  const double huge[5] = {1e9, -1e9, 0, 0, 0};
  j.step(huge, kDt);
  EXPECT_DOUBLE_EQ(j.velocity()[0], 50.0 * kDt);  // clamped to max_acceleration
  EXPECT_DOUBLE_EQ(j.velocity()[1], -50.0 * kDt);
  for (int k = 0; k < 100; ++k) j.step(huge, kDt);
  EXPECT_DOUBLE_EQ(j.velocity()[0], 0.2);  // and to max_velocity
  EXPECT_DOUBLE_EQ(j.velocity()[1], -0.2);
}

TEST(SimulatedJoints, HardStopsAtTheJointLimits) {
  Robot robot = dupont2010();
  SimulatedJoints j(robot, frictionless());
  const double near_top[5] = {0, 0, 0, 0.049, -0.019};
  j.reset(near_top);
  const double out[5] = {0, 0, 0, 4.0, 4.0};
  for (int k = 0; k < 1000; ++k) j.step(out, kDt);
  EXPECT_DOUBLE_EQ(j.position()[3], 0.05);
  EXPECT_DOUBLE_EQ(j.position()[4], -0.018);
  EXPECT_EQ(j.velocity()[3], 0.0);
  EXPECT_EQ(j.velocity()[4], 0.0);
  // reset() clamps into the limits too.
  const double outside[5] = {0, 0, 0, -1.0, 1.0};
  j.reset(outside);
  EXPECT_DOUBLE_EQ(j.position()[3], 0.0);
  EXPECT_DOUBLE_EQ(j.position()[4], -0.018);
}

TEST(SimulatedJoints, CarriagesStopAtTheCoupledLimits) {
  // niti6: l1 - l2 >= 20 mm (carriage spacing). Driven toward each other, the two
  // carriages meet at the limit and stay there, as the joint limits stop each.
  const Robot robot(shipped_robot("niti6"));
  SimulatedJoints j(robot, frictionless());
  const double q0[6] = {0, 0, 0, -0.16, -0.20, -0.25};
  j.reset(q0);
  const double closing[6] = {0, 0, 0, -4.0, 4.0, 0};
  double smallest = 1.0;
  for (int k = 0; k < 1000; ++k) {
    j.step(closing, kDt);
    for (const CoupledConstraint& c : robot.coupled_constraints())
      smallest = std::min(smallest, c.value(j.position()) - c.bound);
  }
  EXPECT_GE(smallest, -1e-12);
  EXPECT_NEAR(j.position()[3] - j.position()[4], 0.02, 1e-12);
  EXPECT_NEAR(j.velocity()[3] - j.velocity()[4], 0.0, 1e-12);
}

TEST(SimulatedJoints, TheEncoderQuantizes) {
  Robot robot = dupont2010();
  PlantSettings s;  // rotation 1e-4 rad, translation 1e-6 m per count
  SimulatedJoints j(robot, s);
  const double q[5] = {0.123456789, -1.0000499, 2.5, 0.0123456789, -0.0500004};
  j.reset(q);
  double m[5];
  j.measured(m);
  const double res[5] = {1e-4, 1e-4, 1e-4, 1e-6, 1e-6};
  for (int i = 0; i < 5; ++i) {
    EXPECT_LE(std::fabs(m[i] - q[i]), res[i] / 2 + 1e-15) << i;
    EXPECT_NEAR(m[i] / res[i], std::round(m[i] / res[i]), 1e-6) << i;  // a whole number of counts
  }
  EXPECT_NEAR(m[0], 0.1235, 1e-12);
  EXPECT_NEAR(m[3], 0.012346, 1e-12);
}

TEST(SimulatedJoints, ANonFiniteCommandCoasts) {
  Robot robot = dupont2010();
  PlantSettings s = frictionless();
  s.rotation.viscous = 2.0;
  SimulatedJoints j(robot, s);
  j.reset(kMid);
  const double push[5] = {10, 0, 0, 0, 0};
  for (int k = 0; k < 50; ++k) j.step(push, kDt);
  const double v = j.velocity()[0];
  const double bad[5] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                         -std::numeric_limits<double>::infinity(), 0, 0};
  j.step(bad, kDt);
  EXPECT_DOUBLE_EQ(j.velocity()[0], v * (1.0 - 2.0 * kDt));  // as a zero command: friction only
  EXPECT_EQ(j.velocity()[1], 0.0);
  EXPECT_EQ(j.velocity()[2], 0.0);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(std::isfinite(j.position()[i]));
}

TEST(SimulatedPlant, PreparesReadsAndWrites) {
  Robot robot = dupont2010();
  SimulatedPlant plant(robot, frictionless());
  EXPECT_EQ(plant.num_joints(), 5);
  const double q0[5] = {0.1, 0.2, 0.3, 0.06, -0.05};  // l1 above its limit
  double now[5];
  plant.prepare(q0, 1.0, now);
  EXPECT_DOUBLE_EQ(now[3], 0.05);
  EXPECT_DOUBLE_EQ(now[0], 0.1);
  ActuatorCommand c;
  c.acceleration[0] = 1.0;
  plant.write(0.0, kDt, c);
  PlantState st;
  plant.read(kDt, st);
  EXPECT_TRUE(st.valid);
  EXPECT_EQ(st.age_s, 0.0);
  EXPECT_DOUBLE_EQ(st.v[0], kDt);
  EXPECT_DOUBLE_EQ(st.q[0], 0.1 + kDt * kDt);
}

// A loop that skipped cycles (late on a loaded machine) reads the plant at a later
// time than its last write reached: the joints have run the last command on to that
// time, so the sample's positions, velocities and time stamp agree (the loop's
// velocity check compares them; before, the joints had moved one period and the
// stamp 27, and a 27 ms stall tripped it).
TEST(SimulatedPlant, AReadAfterSkippedCyclesFindsTheJointsAtThatTime) {
  Robot robot = dupont2010();
  SimulatedPlant plant(robot, frictionless());
  const double q0[5] = {0.1, 0.2, 0.3, 0.0, -0.05};
  double now[5];
  plant.prepare(q0, 1.0, now);
  PlantState st;
  plant.read(kDt, st);  // the first cycle
  ActuatorCommand c;
  c.acceleration[0] = 1.0;
  plant.write(kDt, kDt, c);  // the motion reaches 2 kDt
  plant.read(28 * kDt, st);  // 26 cycles skipped
  const double t = 27 * kDt;  // the command has run this long
  EXPECT_NEAR(st.v[0], t, 1e-12);
  EXPECT_NEAR(st.q[0], 0.1 + 0.5 * t * t, 0.5 * kDt * t);  // semi-implicit Euler in 1 ms steps
  EXPECT_EQ(st.sample_time_s, 28 * kDt);
  // A read at the time the motion has reached moves nothing.
  PlantState again;
  plant.read(28 * kDt, again);
  EXPECT_EQ(again.q[0], st.q[0]);
}

TEST(PlantSettings, BadValuesNameTheirField) {
  Robot robot = dupont2010();
  auto message = [&](PlantSettings s) -> std::string {
    return ctrkit::testing::message_of<std::invalid_argument>(
        [&] { SimulatedJoints j(robot, s); }, "(accepted)");
  };
  PlantSettings s;
  s.rotation.kp = -1.0;
  EXPECT_NE(message(s).find("plant: rotation.kp must be a finite number >= 0"), std::string::npos) << message(s);
  s = PlantSettings();
  s.rotation.kp = -1.5;
  const std::string in_c = message(s);
  EXPECT_NE(in_c.find(", got -1.5"), std::string::npos) << in_c;  // was std::to_string's "-1.500000"
  {
    CommaLocale comma;  // and not "-1,500000" under LC_ALL=de_DE.UTF-8
    if (comma.active()) EXPECT_EQ(message(s), in_c);
  }
  s = PlantSettings();
  s.translation.max_velocity = 0.0;
  EXPECT_NE(message(s).find("translation.max_velocity"), std::string::npos) << message(s);
  s = PlantSettings();
  s.translation.viscous = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(s).find("translation.viscous"), std::string::npos) << message(s);
  s = PlantSettings();
  s.rotation.encoder_resolution = 1e-13;
  EXPECT_NE(message(s).find("rotation.encoder_resolution must be 0 or >= 1e-12"), std::string::npos) << message(s);
  EXPECT_EQ(message(PlantSettings()), "(accepted)");
}
