// The simulated plant's tip load (control/tip_load.hpp): the contact force as a
// fixed point checked against the Euler-Bernoulli cantilever in series with the
// contact spring, no contact reproducing the unloaded tip, warm and cold agreeing,
// the stiffness unit of a relative-stiffness robot as an exact scaling law, the
// settings' checks, and the force feedback laws.
#include "ctrkit/control/tip_load.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "ctrkit/control/safety.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/control/plant_file.hpp"
#include "../test_robots.hpp"
#include "../error_message.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

// One straight tube of length L and bending stiffness EI (N m^2), q = (theta1, l1).
Robot straight_tube(double length, double ei) {
  RobotDescription d;
  d.tubes = {tube({section(length, 0.0, ei)})};
  d.translations = {translation({0}, false, 0.0, 0.05)};
  return Robot(d);
}

std::string error_of(const Robot& robot, const TipLoadSettings& s) {
  return ctrkit::testing::message_of<std::invalid_argument>([&] { TipLoadModel m(robot, s); }, "");
}

}  // namespace

TEST(TipLoad, ContactOnACantileverIsTheSpringInSeriesWithEulerBernoulli) {
  // A wall normal to x, `a` behind the unloaded tip: the tip meets a spring k in
  // series with the cantilever's tip compliance c = L^3 / (3 EI) (small load),
  // so f = k a / (1 + k c) and the tip moves by -f c along x.
  const double L = 0.1, EI = 0.05, c = L * L * L / (3 * EI);
  const Robot robot = straight_tube(L, EI);
  for (const double k : {50.0, 500.0, 5000.0}) {
    const double a = 2e-5;  // m: f L^2 / EI <= 4e-4, the cantilever's linear range
    TipLoadSettings s;
    s.contact = true;
    s.plane_normal = Vec3(-1, 0, 0);
    s.plane_point = Vec3(-a, 0, L);
    s.stiffness = k;
    TipLoadModel model(robot, s);
    const double q[2] = {0.3, 0.0};
    const TipLoadModel::Result& r = model.solve(q, false);
    ASSERT_TRUE(r.converged) << k;
    const double f = k * a / (1 + k * c);
    EXPECT_NEAR(r.contact_force, f, 1e-3 * f) << k;
    EXPECT_NEAR(r.tip->position().x(), -f * c, 1e-3 * f * c) << k;
    // The fixed point itself, to the iteration's tolerance.
    EXPECT_NEAR(r.contact_force, k * r.penetration, k * TipLoadModel::kContactTolerance + 1e-12);
    EXPECT_TRUE(r.force.isApprox(Vec3(-r.contact_force, 0, 0), 1e-15));
  }
}

TEST(TipLoad, TheContactForceReproducesTheTipAsAConstantForce) {
  const Robot robot = niti4();
  ForwardKinematics fk(robot);
  const double q[8] = {0.3, 1.0, -2.0, 0.5, 0.02, -0.02, -0.06, -0.08};
  const Vec3 p0 = fk.solve(q).position(), t0 = fk.solve(q).tangent();
  // The tip 3 mm inside a plane oblique to its tangent, stiff: the robot deflects.
  TipLoadSettings s;
  s.contact = true;
  s.plane_normal = Vec3(-t0.x() - 0.5, -t0.y() + 0.3, -t0.z()).normalized();
  s.plane_point = p0 + 3e-3 * s.plane_normal;
  s.stiffness = 2000.0;
  s.force = Vec3(0.0, 0.01, 0.0);
  TipLoadModel model(robot, s);
  const TipLoadModel::Result& r = model.solve(q, false);
  ASSERT_TRUE(r.converged);
  EXPECT_GT(r.contact_force, 0.05);             // N: well in contact
  EXPECT_LT(r.penetration, 3e-3);               // pushed back out of the surface
  const Vec3 tip = r.tip->position(), force = r.force;
  const int solves_cold = r.solves;
  LoadedForwardKinematics direct(robot);
  TipWrench w;
  w.force = force;
  const LoadedFKResult& d = direct.solve(q, w);
  ASSERT_TRUE(d.converged);
  EXPECT_LT((d.position() - tip).norm(), 1e-12);
  // Warm from itself: one solve, the same answer.
  const TipLoadModel::Result& again = model.solve(q, true);
  ASSERT_TRUE(again.converged);
  EXPECT_EQ(again.solves, 1);
  EXPECT_LT((again.tip->position() - tip).norm(), 1e-12);
  EXPECT_LT(again.solves, solves_cold);
  // Warm from a nearby configuration agrees with cold there.
  double q2[8];
  for (int j = 0; j < 8; ++j) q2[j] = q[j] + (j < 4 ? 1e-3 : 1e-5);
  const Vec3 warm = model.solve(q2, true).tip->position();
  TipLoadModel cold(robot, s);
  const TipLoadModel::Result& rc = cold.solve(q2, false);
  ASSERT_TRUE(rc.converged);
  EXPECT_LT((rc.tip->position() - warm).norm(), 1e-10);
}

TEST(TipLoad, ClearOfThePlaneIsTheUnloadedTip) {
  const Robot robot = twotube();
  const double q[4] = {0.2, 1.0, 0.01, -0.02};
  ForwardKinematics fk(robot);
  const Vec3 p = fk.solve(q).position();
  TipLoadSettings s;
  s.contact = true;
  s.plane_normal = Vec3(0, 0, -1);
  s.plane_point = p + Vec3(0, 0, 1e-3);  // 1 mm beyond the tip along z: no contact
  s.stiffness = 1e4;
  TipLoadModel model(robot, s);
  const TipLoadModel::Result& r = model.solve(q, false);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.contact_force, 0.0);
  EXPECT_EQ(r.force, Vec3::Zero());
  EXPECT_NEAR(r.penetration, -1e-3, 1e-12);
  EXPECT_LT((r.tip->position() - p).norm(), 1e-12);
}

TEST(TipLoad, StiffnessUnitOfARelativeRobotIsAnExactScaling) {
  // The equations depend on F / EI only: unit u with force F is unit 2u with 2F.
  const Robot robot = dupont2010();
  const double q[5] = {0.0, 1.5, 2.5, 0.02, -0.05};
  TipLoadSettings a;
  a.force = Vec3(0.02, -0.01, 0.005);
  a.stiffness_unit = 0.05;
  TipLoadSettings b = a;
  b.force *= 2;
  b.stiffness_unit *= 2;
  TipLoadModel ma(robot, a), mb(robot, b);
  const TipLoadModel::Result& ra = ma.solve(q, false);
  ASSERT_TRUE(ra.converged);
  const Vec3 pa = ra.tip->position();
  const TipLoadModel::Result& rb = mb.solve(q, false);
  ASSERT_TRUE(rb.converged);
  EXPECT_LT((rb.tip->position() - pa).norm(), 1e-11);
  ForwardKinematics fk(robot);
  EXPECT_GT((fk.solve(q).position() - pa).norm(), 1e-4);  // the force does deflect it
  EXPECT_NEAR(ma.robot().description().tubes[2].sections[1].bending_stiffness, 0.07 * 0.05, 1e-15);
  EXPECT_FALSE(ma.robot().description().relative_stiffness);
}

TEST(TipLoad, SettingsTheModelCannotUseAreRefusedByName) {
  TipLoadSettings s;
  s.force = Vec3(0.01, 0, 0);
  const std::string rel = error_of(dupont2010(), s);
  EXPECT_NE(rel.find("needs load.stiffness_unit"), std::string::npos) << rel;
  EXPECT_NE(rel.find("dupont2010"), std::string::npos) << rel;
  s.stiffness_unit = 0.05;
  EXPECT_NE(error_of(niti4(), s).find("only for robots with relative stiffness"), std::string::npos);
  s.stiffness_unit = 0.0;
  s.contact = true;
  s.stiffness = 100.0;
  s.plane_normal = Vec3(0, 0, 2);
  EXPECT_EQ(error_of(niti4(), s), "plant: load.contact.normal must be a unit vector, got length 2");
  s.plane_normal = Vec3(0, 0, 1);
  s.stiffness = 0.0;
  EXPECT_EQ(error_of(niti4(), s), "plant: load.contact.stiffness must be a finite number > 0 (N/m), got 0");
  s.stiffness = 100.0;
  s.plane_point = Vec3(0, std::numeric_limits<double>::quiet_NaN(), 0);
  EXPECT_EQ(error_of(niti4(), s), "plant: load.contact.point must be three finite numbers");
  s.plane_point = Vec3::Zero();
  s.feedback_scale = -1.0;
  EXPECT_EQ(error_of(niti4(), s), "plant: load.feedback_scale must be a finite number >= 0, got -1");
  // A constant force no tube carries is refused as every loaded solve refuses it (it
  // was accepted, and load_not_converged held the robot every cycle).
  s = TipLoadSettings();
  s.force = Vec3(1e300, 0, 0);
  const std::string huge = error_of(niti4(), s);
  EXPECT_NE(huge.find("robot 'niti4': the tip force 1e+300 N is"), std::string::npos) << huge;
  EXPECT_NE(huge.find("that no elastic tube carries"), std::string::npos) << huge;
  // PlantSettings' validate checks its load too.
  PlantSettings p;
  p.load.force = Vec3(std::numeric_limits<double>::infinity(), 0, 0);
  EXPECT_THROW(validate(p), std::invalid_argument);
  EXPECT_FALSE(PlantSettings().load.active());
}

TEST(TipLoad, FeedbackLawsAndTheirSaturation) {
  const Vec3 slave(0.010, 0, 0), master(0, 0, 0), tip(0, 0.5, 0);
  Vec3 f, paper;
  ASSERT_TRUE(feedback_force(slave, master, 200.0, 3.0, paper));
  ASSERT_TRUE(loop_feedback_force(ForceFeedback::kPositionError, slave, master, 200.0, tip, 2.0, 3.0, f));
  EXPECT_EQ(f, paper);  // the paper's law, the tip load ignored
  ASSERT_TRUE(loop_feedback_force(ForceFeedback::kTipLoad, slave, master, 200.0, tip, 2.0, 3.0, f));
  EXPECT_TRUE(f.isApprox(Vec3(0, 1.0, 0), 1e-15));
  ASSERT_TRUE(loop_feedback_force(ForceFeedback::kBoth, slave, master, 200.0, tip, 2.0, 3.0, f));
  EXPECT_TRUE(f.isApprox(Vec3(2.0, 1.0, 0), 1e-15));
  // Each law saturated, then the sum (2 N + 3 N here): finite for an absurd tip force.
  ASSERT_TRUE(loop_feedback_force(ForceFeedback::kBoth, slave, master, 200.0, tip, 10.0, 3.0, f));
  EXPECT_NEAR(f.norm(), 3.0, 1e-12);
  EXPECT_TRUE(f.normalized().isApprox(Vec3(2.0, 3.0, 0).normalized(), 1e-12));
  ASSERT_TRUE(loop_feedback_force(ForceFeedback::kTipLoad, slave, master, 200.0, Vec3(1e308, -1e308, 0), 1e10,
                                  3.0, f));
  EXPECT_NEAR(f.norm(), 3.0, 1e-12);
  EXPECT_FALSE(loop_feedback_force(ForceFeedback::kTipLoad, slave, master, 200.0,
                                   Vec3(std::numeric_limits<double>::quiet_NaN(), 0, 0), 1.0, 3.0, f));
  EXPECT_EQ(f, Vec3::Zero());
  EXPECT_STREQ(force_feedback_name(ForceFeedback::kBoth), "both");
}

namespace {
std::string plant_error(const std::string& text) {
  return ctrkit::testing::message_of<PlantFileError>([&] { parse_plant_yaml(text, "plant.yaml"); }, "");
}
}  // namespace

TEST(TipLoad, PlantFilesReadTheLoadSection) {
  const PlantSettings p = parse_plant_yaml(
      "load:\n  force: [0, 0.01, -0.02]\n  contact:\n    point: [0, 0, 0.2175]\n    normal: [0, 0, -2]\n"
      "    stiffness: 500\n  stiffness_unit: 0.049\n  feedback: both\n  feedback_scale: 0.5\n",
      "plant.yaml");
  EXPECT_EQ(p.load.force, Vec3(0, 0.01, -0.02));
  EXPECT_TRUE(p.load.contact);
  EXPECT_EQ(p.load.plane_point, Vec3(0, 0, 0.2175));
  EXPECT_EQ(p.load.plane_normal, Vec3(0, 0, -1));  // normalised
  EXPECT_EQ(p.load.stiffness, 500.0);
  EXPECT_EQ(p.load.stiffness_unit, 0.049);
  EXPECT_EQ(p.load.feedback, ForceFeedback::kBoth);
  EXPECT_EQ(p.load.feedback_scale, 0.5);
  EXPECT_EQ(p.rotation.kp, PlantSettings().rotation.kp);  // the actuators keep their defaults
  EXPECT_NO_THROW(validate(p));
  EXPECT_FALSE(parse_plant_yaml("rotation: {kp: 1}\n", "plant.yaml").load.active());
  // Errors name the file and the key.
  EXPECT_EQ(plant_error("load: {feedback: haptic}\n"),
            "plant.yaml: load.feedback: must be position_error, tip_load or both, got 'haptic'");
  EXPECT_EQ(plant_error("load: {force: [1, 2]}\n"),
            "plant.yaml: load.force: must be a list of three numbers [x, y, z], got [1, 2]");
  EXPECT_EQ(plant_error("load: {contact: {point: [0, 0, 0], normal: [0, 0, 0], stiffness: 1}}\n"),
            "plant.yaml: load.contact.normal: must be a non-zero vector, got [0, 0, 0]");
  EXPECT_EQ(plant_error("load: {contact: {point: [0, 0, 0], stiffness: 1}}\n"),
            "plant.yaml: load.contact: needs point, normal and stiffness");
  EXPECT_EQ(plant_error("load: {contact: {point: [0, 0, 0], normal: [0, 0, 1], stiffness: 0}}\n").substr(0, 37),
            "plant.yaml: load.contact.stiffness: m");
  EXPECT_EQ(plant_error("load: {weight: 1}\n").substr(0, 36), "plant.yaml: load: unknown key 'weigh");
  EXPECT_EQ(plant_error("load: {force: [.nan, 0, 0]}\n").substr(0, 32), "plant.yaml: load.force x: must b");
}
