// What the cycle reports of the slave while it cannot see it (control/cycle.hpp,
// step 3): the slave tip and the measured joints stay the last known ones (the
// start joints' before any measurement), never zeros, and the flag says why.
// Before, telemetry and feedback packets showed the tip at the base (0, 0, 0)
// for as long as an external plant was lost.
#include "ctrkit/control/cycle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "fakes.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

Vec3 tip_of(const Robot& r, const double* q) {
  ForwardKinematics fk(r);
  return fk.solve(q).position();
}

Vec3 slave(const CycleOutputs& o) { return Vec3(o.slave_p[0], o.slave_p[1], o.slave_p[2]); }
Vec3 recorded(const CycleOutputs& o) { return Vec3(o.record.slave_p[0], o.record.slave_p[1], o.record.slave_p[2]); }

}  // namespace

TEST(ControlCycleLostPlant, TheSlaveTipStaysTheLastKnownOne) {
  Robot robot = dupont2010();
  FakeIK ik;
  ControlCycle cycle(robot, ik, LoopSettings(), PlantSettings());
  cycle.reset(kQ0);
  const Vec3 home = tip_of(robot, kQ0);
  CycleInputs in;
  in.plant.valid = false;  // an external driver that has not spoken yet
  for (int k = 0; k < 3; ++k) {
    in.time = k * 1e-3;
    const CycleOutputs& o = cycle.step(in);
    EXPECT_EQ(o.safety & kSafetyPlantLost, kSafetyPlantLost);
    EXPECT_LT((slave(o) - home).norm(), 1e-12) << "before any measurement: the start joints' tip";
    EXPECT_LT((recorded(o) - home).norm(), 1e-12);
    for (int j = 0; j < 5; ++j) EXPECT_EQ(o.record.q_measured[j], kQ0[j]);
  }
  // A measurement at other joints: its tip.
  const double q1[5] = {0.2, 1.4, 2.6, 0.025, -0.045};
  const Vec3 tip1 = tip_of(robot, q1);
  in.plant.valid = true;
  for (int j = 0; j < 5; ++j) in.plant.q[j] = q1[j];
  in.time = 0.01;
  const CycleOutputs& seen = cycle.step(in);
  EXPECT_EQ(seen.safety & kSafetyPlantLost, 0u);
  EXPECT_LT((slave(seen) - tip1).norm(), 1e-9);
  // Lost again, then a non-finite measurement: still tip1 (not zeros), flagged.
  in.plant.valid = false;
  in.time = 0.011;
  const CycleOutputs& lost = cycle.step(in);
  EXPECT_EQ(lost.safety & kSafetyPlantLost, kSafetyPlantLost);
  EXPECT_LT((slave(lost) - tip1).norm(), 1e-9);
  EXPECT_LT((recorded(lost) - tip1).norm(), 1e-9);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(lost.record.q_measured[j], q1[j]);
  EXPECT_EQ(lost.force[0], 0.0);  // and no force feedback from a stale tip
  in.plant.valid = true;
  in.plant.q[2] = std::numeric_limits<double>::quiet_NaN();
  in.time = 0.012;
  const CycleOutputs& nan = cycle.step(in);
  EXPECT_EQ(nan.safety & kSafetyNotFinite, kSafetyNotFinite);
  EXPECT_LT((slave(nan) - tip1).norm(), 1e-9);
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isfinite(nan.slave_p[k]) && std::isfinite(nan.slave_t[k]));
  // A reset forgets it: the new start joints' tip.
  cycle.reset(kQ0);
  in.plant.valid = false;
  in.time = 0.0;
  EXPECT_LT((slave(cycle.step(in)) - home).norm(), 1e-12);
}
