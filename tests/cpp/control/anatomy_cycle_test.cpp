// The control cycle inside an anatomy (LoopSettings::anatomy): the measured joints'
// clearance every cycle (held below the margin), the IK keeping the commanded joints
// clear, and the virtual fixture when the master pushes into the wall: the tip stays
// clear, the answer is commanded with the fixture flag, and the wall's force pushes
// the master back, zero far from the wall.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "ctrkit/clearance.hpp"
#include "ctrkit/control/command_follower.hpp"
#include "ctrkit/control/cycle.hpp"
#include "ctrkit/control/safety.hpp"
#include "ctrkit/control/simulated_plant.hpp"
#include "../test_meshes.hpp"
#include "fakes.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

constexpr double kMargin = 3e-4;


LoopSettings anatomy_settings(std::shared_ptr<const Anatomy> a) {
  LoopSettings s;
  s.anatomy.anatomy = std::move(a);
  s.anatomy.clearance = kMargin;
  s.ik_budget.max_microseconds = 0.0;  // evaluations only: the same cycles on any machine
  return s;
}

}  // namespace

TEST(Safety, TheWallForceIsZeroFarFromTheWallAndPushesTheMasterBackSaturated) {
  const Vec3 n(0.0, 0.0, 1.0), slave(0.01, 0.02, 0.03);
  Vec3 f;
  // Pushed 1 mm into the wall (the master beyond the slave, against n), at the margin: 500 N/m x 1 mm.
  ASSERT_TRUE(wall_force(slave, slave - 1e-3 * n, n, 3e-4, 3e-4, 1e-3, 500.0, 3.0, f));
  EXPECT_NEAR((f - 0.5 * n).norm(), 0.0, 1e-12);
  // Half the fixture range above the margin: half of it; at the range's end and beyond: zero.
  ASSERT_TRUE(wall_force(slave, slave - 1e-3 * n, n, 8e-4, 3e-4, 1e-3, 500.0, 3.0, f));
  EXPECT_NEAR(f.z(), 0.25, 1e-12);
  ASSERT_TRUE(wall_force(slave, slave - 1e-3 * n, n, 1.3e-3, 3e-4, 1e-3, 500.0, 3.0, f));
  EXPECT_EQ(f.norm(), 0.0);
  // A master on the free side (pulling away) or beside the slave along the wall: zero.
  ASSERT_TRUE(wall_force(slave, slave + 1e-3 * n, n, 3e-4, 3e-4, 1e-3, 500.0, 3.0, f));
  EXPECT_EQ(f.norm(), 0.0);
  ASSERT_TRUE(wall_force(slave, slave + Vec3(2e-3, 0, 0), n, 3e-4, 3e-4, 1e-3, 500.0, 3.0, f));
  EXPECT_EQ(f.norm(), 0.0);
  // Saturated, and finite for any finite input; refused (zero) for a NaN.
  ASSERT_TRUE(wall_force(slave, Vec3(0, 0, -1e307), n, 3e-4, 3e-4, 1e-3, 500.0, 3.0, f));
  EXPECT_NEAR(f.z(), 3.0, 1e-12);
  EXPECT_FALSE(wall_force(slave, Vec3(0, 0, NAN), n, 3e-4, 3e-4, 1e-3, 500.0, 3.0, f));
  EXPECT_EQ(f.norm(), 0.0);
}

TEST(AnatomyCycle, AStrategyThatCannotKeepAClearanceIsRefusedWhenBuilt) {
  const Robot r(shipped_robot("niti6"));
  FakeIK fake;  // as the fitted model's IK: it knows the tip, not the backbone
  try {
    ControlCycle cycle(r, fake, anatomy_settings(niti6_lumen(r, true)), PlantSettings());
    FAIL() << "built";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cannot keep a clearance"), std::string::npos) << e.what();
  }
  const auto unbuilt = niti6_lumen(r, false);
  ExactCycleIK exact(r);
  EXPECT_THROW(ControlCycle(r, exact, anatomy_settings(unbuilt), PlantSettings()), std::invalid_argument);
}

TEST(AnatomyCycle, MeasuredJointsThroughTheWallHoldWithTheClearanceFlag) {
  const Robot r(shipped_robot("niti6"));
  ExactCycleIK ik(r);
  ControlCycle cycle(r, ik, anatomy_settings(niti6_lumen(r, true)), PlantSettings());
  cycle.reset(kNiti6LumenJoints);
  ForwardKinematics fk(r);
  const FKResult tip = fk.solve(kNiti6LumenJoints);
  CycleInputs in;
  in.plant.valid = true;
  in.command.present = true;
  for (int k = 0; k < 3; ++k) {
    in.command.p[k] = tip.position()[k];
    in.command.t[k] = tip.tangent()[k];
  }
  for (int j = 0; j < 6; ++j) in.plant.q[j] = kNiti6LumenJoints[j];
  const CycleOutputs& clear = cycle.step(in);
  EXPECT_EQ(clear.safety & kSafetyHolds, 0u) << clear.safety;
  // 3.3 mm: beyond the grid's 3 mm band, where it is the coarse grid's figure (docs/clearance.md).
  EXPECT_NEAR(clear.record.clearance, 0.004 * std::cos(3.14159265358979 / 48) - 0.7e-3, 4e-4);
  // The robot turned 0.3 rad about z: its bent tip 3-4 mm into the wall.
  in.time = 1e-3;
  in.command.time = 1e-3;
  for (int i = 0; i < 3; ++i) in.plant.q[i] = kNiti6LumenJoints[i] + 0.3;
  const CycleOutputs& through = cycle.step(in);
  EXPECT_TRUE(through.safety & kSafetyClearance) << through.safety;
  EXPECT_TRUE(through.actuator.hold);
  EXPECT_LT(through.record.clearance, 0.0);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(through.force[k], 0.0);
  bool named = false;
  for (const SafetyFlagInfo& f : kSafetyFlags) named = named || (f.bit == kSafetyClearance && std::string(f.name) == "clearance");
  EXPECT_TRUE(named);
  EXPECT_TRUE(kSafetyHolds & kSafetyClearance);
  EXPECT_FALSE(kSafetyHolds & kSafetyFixture);
}

TEST(AnatomyCycle, PushedIntoTheWallTheTipStaysClearAndTheWallPushesTheMasterBack) {
  const Robot r(shipped_robot("niti6"));
  const auto a = niti6_lumen(r, true);
  LoopSettings s = anatomy_settings(a);
  ExactCycleIK ik(r);
  PlantSettings plant;
  ControlCycle cycle(r, ik, s, plant);
  SimulatedPlant sim(r, plant);
  double q_now[6];
  sim.prepare(kNiti6LumenJoints, 1.0, q_now);
  cycle.reset(kNiti6LumenJoints);
  ForwardKinematics fk(r);
  const FKResult tip = fk.solve(kNiti6LumenJoints);
  // Sideways to the tip's tangent, 8 mm in 1.6 s (5 mm/s), then held there for 0.4 s:
  // the lumen (radius 4 mm, the tube 0.7 mm) is left after about 3 mm.
  const Vec3 side = tip.tangent().cross(Vec3::UnitZ()).normalized();
  ClearanceSettings exact_settings;
  exact_settings.exact = true;
  BackboneClearance exact(r, a, exact_settings);
  ForwardKinematics check(r);
  const double dt = 1e-3;
  CycleInputs in;
  int fixture = 0, clearance_holds = 0, checked = 0;
  double lowest_commanded = INFINITY, lowest_measured = INFINITY, largest_wall = 0.0;
  double far_wall = 0.0;  // the wall force while the master is within 1 mm of the start
  Vec3 slave_at_fixture = Vec3::Zero(), slave_end = Vec3::Zero(), master_end = Vec3::Zero();
  for (int c = 0; c < 2000; ++c) {
    const double t = c * dt;
    const Vec3 master = tip.position() + side * (0.008 * std::min(t / 1.6, 1.0));
    in.time = t;
    in.command.present = true;
    in.command.time = t;
    for (int k = 0; k < 3; ++k) {
      in.command.p[k] = master[k];
      in.command.t[k] = tip.tangent()[k];
    }
    sim.read(t, in.plant);
    const CycleOutputs& out = cycle.step(in);
    sim.write(t, dt, out.actuator);
    ASSERT_EQ(out.safety & kSafetyFaults, 0u) << "cycle " << c << " safety " << out.safety;
    const Vec3 wall(out.record.wall_force[0], out.record.wall_force[1], out.record.wall_force[2]);
    const Vec3 sp(out.slave_p[0], out.slave_p[1], out.slave_p[2]);
    if ((master - tip.position()).norm() < 1e-3) far_wall = std::max(far_wall, wall.norm());
    if (out.safety & kSafetyFixture) {
      if (fixture++ == 0) slave_at_fixture = sp;
      // The wall's force pushes the master back toward the free side (against the push).
      if (wall.norm() > 0.0) EXPECT_LT(wall.dot(master - sp), 0.0) << c;
    }
    clearance_holds += (out.safety & kSafetyClearance) != 0;
    largest_wall = std::max(largest_wall, wall.norm());
    EXPECT_LE(Vec3(out.force[0], out.force[1], out.force[2]).norm(), s.force_limit + 1e-12);
    if (std::isfinite(out.record.clearance)) lowest_measured = std::min(lowest_measured, out.record.clearance);
    if (c % 25 == 0) {  // the commanded joints, with exact distances
      ASSERT_TRUE(check.solve(out.record.q_desired).converged);
      lowest_commanded = std::min(lowest_commanded, exact.evaluate(check, out.record.q_desired, INFINITY).closest.clearance);
      ++checked;
    }
    slave_end = sp;
    master_end = master;
  }
  EXPECT_GT(checked, 70);
  // The grid errs by at most 0.02 mm near the wall (docs/performance.md).
  EXPECT_GE(lowest_commanded, kMargin - 2e-5);
  EXPECT_GE(lowest_measured, kMargin - 1e-4);  // the measured joints lag the commanded ones
  EXPECT_GT(fixture, 200);
  EXPECT_EQ(far_wall, 0.0);
  EXPECT_GT(largest_wall, 0.3);  // N: the master ends 3-5 mm beyond the wall
  // The tip stopped at the wall: the master ended far beyond it.
  EXPECT_GT((master_end - slave_end).norm(), 3e-3);
  EXPECT_LT(clearance_holds, 20);
  RecordProperty("fixture_cycles", fixture);
  RecordProperty("clearance_holds", clearance_holds);
  RecordProperty("lowest_measured_clearance_mm", std::to_string(lowest_measured * 1e3));
  RecordProperty("slave_moved_along_wall_mm", std::to_string((slave_end - slave_at_fixture).norm() * 1e3));
}

TEST(AnatomyCycle, ThePlannersSimulationKeepsTheClearanceAndRecordsIt) {
  const Robot r(shipped_robot("niti6"));
  const LoopSettings s = anatomy_settings(niti6_lumen(r, true));
  FollowerSimulation sim(r, s, kNiti6LumenJoints);
  ForwardKinematics fk(r);
  const FKResult tip = fk.solve(kNiti6LumenJoints);
  const Vec3 side = tip.tangent().cross(Vec3::UnitZ()).normalized();
  const int n = 600;
  std::vector<double> commands(6 * n);
  std::vector<int> budget(n, 8);
  for (int c = 0; c < n; ++c)
    for (int k = 0; k < 3; ++k) {
      commands[6 * c + k] = tip.position()[k] + side[k] * 0.008 * c / n;
      commands[6 * c + 3 + k] = tip.tangent()[k];
    }
  std::vector<FollowRecord> rec(n);
  sim.run(budget.data(), commands.data(), n, rec.data());
  int fixture = 0;
  for (const FollowRecord& f : rec) {
    EXPECT_GE(f.clearance, kMargin) << f.safety;
    fixture += (f.safety & kSafetyFixture) != 0;
  }
  EXPECT_GT(fixture, 0);
  // A fork repeats the same cycles.
  FollowerSimulation fork(sim);
  std::vector<FollowRecord> a(10), b(10);
  sim.run(budget.data(), commands.data() + 6 * (n - 10), 10, a.data());
  fork.run(budget.data(), commands.data() + 6 * (n - 10), 10, b.data());
  for (int c = 0; c < 10; ++c) EXPECT_EQ(a[c].clearance, b[c].clearance);
}
