// The control cycle with a tip load on the plant (PlantSettings::load): the slave
// tip is the loaded model's, the modelled force is recorded, the force feedback
// follows the chosen law, an unconverged loaded tip holds with its own flag, and
// a robot that cannot carry the load is refused when the cycle is built.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "ctrkit/control/cycle.hpp"
#include "ctrkit/control/safety.hpp"
#include "ctrkit/control/tip_load.hpp"
#include "fakes.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

constexpr double kQ[8] = {0.3, 1.0, -2.0, 0.5, 0.02, -0.02, -0.06, -0.08};  // niti4, within its limits

struct ContactBench {
  Robot robot = niti4();
  FakeIK ik;
  PlantSettings plant;
  std::unique_ptr<ControlCycle> cycle;
  CycleInputs in;
  Vec3 free_tip, free_tangent;

  ContactBench() {
    ForwardKinematics fk(robot);
    free_tip = fk.solve(kQ).position();
    free_tangent = fk.solve(kQ).tangent();
    // A wall across the tangent with the unloaded tip 2 mm inside it, 1000 N/m.
    plant.load.contact = true;
    plant.load.plane_normal = (-free_tangent + Vec3(0.4, 0.0, 0.0)).normalized();
    plant.load.plane_point = free_tip + 2e-3 * plant.load.plane_normal;
    plant.load.stiffness = 1000.0;
  }
  void build(LoopSettings s = {}) {
    cycle = std::make_unique<ControlCycle>(robot, ik, s, plant);
    cycle->reset(kQ);
    for (int j = 0; j < 8; ++j) in.plant.q[j] = kQ[j];
    in.plant.valid = true;
  }
  const CycleOutputs& step(double t, const Vec3& master) {
    in.time = t;
    in.command.present = true;
    in.command.time = t;
    for (int k = 0; k < 3; ++k) {
      in.command.p[k] = master[k];
      in.command.t[k] = free_tangent[k];
    }
    return cycle->step(in);
  }
};

}  // namespace

TEST(ContactCycle, TheSlaveTipIsTheLoadedTipAndItsForceIsRecorded) {
  ContactBench b;
  b.build();
  TipLoadModel reference(b.robot, b.plant.load);
  const TipLoadModel::Result& ref = reference.solve(kQ, false);
  ASSERT_TRUE(ref.converged);
  ASSERT_GT(ref.contact_force, 0.2);  // N: the wall pushes
  for (int c = 0; c < 3; ++c) {  // cold, then warm cycles: the same tip
    const CycleOutputs& out = b.step(1e-3 * c, b.free_tip);
    ASSERT_EQ(out.safety & ~kSafetyRateLimited, 0u) << out.safety;
    const Vec3 sp(out.slave_p[0], out.slave_p[1], out.slave_p[2]);
    EXPECT_LT((sp - ref.tip->position()).norm(), 1e-10);
    EXPECT_GT((sp - b.free_tip).norm(), 1e-3);  // deflected by the contact
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(out.record.tip_force[k], ref.force[k], 1e-8);
    // The paper's law by default: gain * (slave - master).
    Vec3 expect;
    ASSERT_TRUE(feedback_force(sp, b.free_tip, 200.0, 3.0, expect));
    EXPECT_LT((Vec3(out.force[0], out.force[1], out.force[2]) - expect).norm(), 1e-12);
  }
}

TEST(ContactCycle, TipLoadFeedbackReflectsTheModelledContactForce) {
  ContactBench b;
  b.plant.load.feedback = ForceFeedback::kTipLoad;
  b.plant.load.feedback_scale = 2.0;
  b.build();
  const CycleOutputs& out = b.step(0.0, b.free_tip);
  ASSERT_EQ(out.safety & ~kSafetyRateLimited, 0u);
  const Vec3 tip_force(out.record.tip_force[0], out.record.tip_force[1], out.record.tip_force[2]);
  ASSERT_GT(tip_force.norm(), 0.2);
  Vec3 expect = 2.0 * tip_force;
  if (expect.norm() > 3.0) expect *= 3.0 / expect.norm();
  EXPECT_LT((Vec3(out.force[0], out.force[1], out.force[2]) - expect).norm(), 1e-12);
  // It points out of the surface, as the wall pushes the tip.
  EXPECT_GT(Vec3(out.force[0], out.force[1], out.force[2]).dot(b.plant.load.plane_normal), 0.0);
}

TEST(ContactCycle, AConstantForceDeflectsTheSlaveTip) {
  ContactBench b;
  b.plant.load = TipLoadSettings();
  b.plant.load.force = Vec3(0.0, 0.05, 0.0);
  b.build();
  const CycleOutputs& out = b.step(0.0, b.free_tip);
  ASSERT_EQ(out.safety & ~kSafetyRateLimited, 0u);
  LoadedForwardKinematics fk(b.robot);
  TipWrench w;
  w.force = b.plant.load.force;
  const Vec3 expect = fk.solve(kQ, w).position();
  EXPECT_LT((Vec3(out.slave_p[0], out.slave_p[1], out.slave_p[2]) - expect).norm(), 1e-10);
  EXPECT_GT(expect.y() - b.free_tip.y(), 1e-3);
  EXPECT_EQ(out.record.tip_force[1], 0.05);
}

TEST(ContactCycle, AnUnconvergedLoadedTipHoldsWithItsFlagAndNoForce) {
  ContactBench b;
  LoopSettings s;
  s.fk_max_iterations = 1;  // one Newton step per load level: the loaded solve cannot converge
  b.build(s);
  const int calls = b.ik.calls;
  const CycleOutputs& out = b.step(0.0, b.free_tip);
  EXPECT_TRUE(out.safety & kSafetyLoadNotConverged) << out.safety;
  EXPECT_TRUE(out.actuator.hold);
  EXPECT_EQ(b.ik.calls, calls);  // the IK is not asked
  for (int k = 0; k < 3; ++k) EXPECT_EQ(out.force[k], 0.0);
  for (int j = 0; j < 8; ++j) EXPECT_EQ(out.actuator.q_desired[j], kQ[j]);
  EXPECT_TRUE(kSafetyFaults & kSafetyLoadNotConverged);
  bool named = false;
  for (const SafetyFlagInfo& f : kSafetyFlags) named = named || (f.bit == kSafetyLoadNotConverged &&
                                                                std::string(f.name) == "load_not_converged");
  EXPECT_TRUE(named);
}

TEST(ContactCycle, ARobotThatCannotCarryTheLoadIsRefusedWhenBuilt) {
  Robot robot = dupont2010();
  FakeIK ik;
  PlantSettings plant;
  plant.load.force = Vec3(0.01, 0, 0);
  try {
    ControlCycle cycle(robot, ik, LoopSettings(), plant);
    FAIL() << "built";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("needs load.stiffness_unit"), std::string::npos) << e.what();
  }
  plant.load.stiffness_unit = 0.05;  // N m^2 per unit of relative stiffness
  ControlCycle cycle(robot, ik, LoopSettings(), plant);
  cycle.reset(kQ0);
  CycleInputs in;
  for (int j = 0; j < 5; ++j) in.plant.q[j] = kQ0[j];
  in.plant.valid = true;
  EXPECT_EQ(cycle.step(in).safety & kSafetyFaults, 0u);
}
