#include "ctrkit/robot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "comma_locale.hpp"
#include "test_robots.hpp"
#include "error_message.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

// The message of the std::invalid_argument thrown for description d.
std::string error_of(const RobotDescription& d) {
  return ctrkit::testing::message_of<std::invalid_argument>([&] { Robot r(d); }, "");
}

}  // namespace

TEST(Robot, Dupont2010JointLayout) {
  Robot r = dupont2010();
  EXPECT_EQ(r.num_tubes(), 3);
  EXPECT_EQ(r.num_joints(), 5);
  EXPECT_EQ(r.joint_name(0), "theta1");
  EXPECT_EQ(r.joint_name(3), "l1");
  EXPECT_EQ(r.joint_name(4), "l3");  // an unnamed translation is named after its first tube
  EXPECT_EQ(r.base_translation(), 0);
  ASSERT_EQ(r.num_free_translations(), 1);
  EXPECT_NEAR(r.tube(2).length(), 0.243, 1e-15);
}

TEST(Robot, PlaceFollowsMODELConventions) {
  Robot r = dupont2010();
  const double q[5] = {0.1, 0.2, 0.3, 0.02, -0.05};
  TubePlacement p;
  r.place(q, p);
  EXPECT_DOUBLE_EQ(p.l1, 0.02);
  EXPECT_DOUBLE_EQ(p.offset[0], 0.0);
  EXPECT_DOUBLE_EQ(p.offset[1], 0.0);    // tube 2 moves with tube 1
  EXPECT_DOUBLE_EQ(p.offset[2], -0.05);  // l3 is d_3, relative to tube 1
  EXPECT_DOUBLE_EQ(p.theta[2], 0.3);
  double d[3];
  const double free_value = -0.03;
  r.reduced_offsets(&free_value, d);
  EXPECT_DOUBLE_EQ(d[2], -0.03);
  EXPECT_DOUBLE_EQ(d[1], 0.0);
}

TEST(Robot, BaseReferencedTranslationIsRelativeToL1) {
  RobotDescription d;
  d.tubes = {tube({section(0.1, 0.2, 1.0)}), tube({section(0.2, 0.1, 0.5)})};
  d.translations = {translation({0}, false, 0.0, 0.1), translation({1}, false, -0.1, 0.1)};
  Robot r(d);
  const double q[4] = {0, 0, 0.03, 0.01};
  TubePlacement p;
  r.place(q, p);
  EXPECT_DOUBLE_EQ(p.offset[1], 0.01 - 0.03);
}

TEST(Robot, CheckJoints) {
  Robot r = dupont2010();
  const double ok[5] = {100.0, -7.0, 3.0, 0.0, -0.018};
  EXPECT_EQ(r.check_joints(ok, 5), "");
  const double out[5] = {0, 0, 0, 0, -0.1};
  EXPECT_NE(r.check_joints(out, 5).find("l3 = -0.1 is outside its limits"), std::string::npos);
  EXPECT_EQ(r.check_joints(out, 5, /*enforce_limits=*/false), "");
  const double nan[5] = {0, std::nan(""), 0, 0, -0.02};
  EXPECT_NE(r.check_joints(nan, 5).find("theta2 must be finite"), std::string::npos);
  EXPECT_NE(r.check_joints(ok, 4).find("expected 5 joint values, got 4"), std::string::npos);
}

// A description the core cannot use is its one input error (ctrkit.InputError in Python).
TEST(Robot, AnInvalidDescriptionIsAnInputError) {
  RobotDescription d = dupont2010_description();
  d.tubes[1].sections[0].length = -0.01;
  EXPECT_THROW(Robot{d}, InputError);
}

TEST(Robot, ValidationNamesTheField) {
  RobotDescription d = dupont2010_description();
  d.tubes[1].sections[0].length = -0.01;
  EXPECT_NE(error_of(d).find("tube 2, section 1: length must be a finite number > 0, got -0.01"),
            std::string::npos)
      << error_of(d);

  d = dupont2010_description();
  d.tubes[2].sections[1].bending_stiffness = 0.0;
  EXPECT_NE(error_of(d).find("tube 3, section 2: bending stiffness"), std::string::npos);

  d = dupont2010_description();
  d.tubes[0].sections[0].curvature = std::numeric_limits<double>::infinity();
  EXPECT_NE(error_of(d).find("tube 1, section 1: curvature must be finite"), std::string::npos);

  d = dupont2010_description();
  d.tubes[0].inner_diameter = 3e-3;
  EXPECT_NE(error_of(d).find("tube 1: inner diameter"), std::string::npos);

  d = dupont2010_description();
  d.tubes[2].outer_diameter = 2.0e-3;  // tube 2's ID is 1.97 mm
  EXPECT_NE(error_of(d).find("tube 3: outer diameter 0.002 m does not fit inside tube 2"),
            std::string::npos)
      << error_of(d);

  d = dupont2010_description();
  d.translations[1].lower = 0.0;
  d.translations[1].upper = -0.01;
  EXPECT_NE(error_of(d).find("joints.translations[2]: lower limit 0 is above upper limit -0.01"),
            std::string::npos);

  d = dupont2010_description();
  d.translations[1].tubes = {1};  // tube 2 is already in the l1 group
  EXPECT_NE(error_of(d).find("already moved"), std::string::npos);

  d = dupont2010_description();
  d.translations[0].relative_to_tube1 = true;
  EXPECT_NE(error_of(d).find("cannot be relative to tube 1"), std::string::npos);

  d = dupont2010_description();
  d.translations[1].tubes = {5};
  EXPECT_NE(error_of(d).find("tube 6 does not exist"), std::string::npos);

  d = dupont2010_description();
  d.tubes.clear();
  EXPECT_NE(error_of(d).find("at least one tube"), std::string::npos);

  d = dupont2010_description();
  d.tubes.assign(kMaxTubes + 1, d.tubes[2]);
  EXPECT_NE(error_of(d).find("at most"), std::string::npos);

  d = dupont2010_description();
  d.translations[0].name = "theta2";
  EXPECT_NE(error_of(d).find("'theta2' is used twice"), std::string::npos);

  d = dupont2010_description();
  d.rotations.resize(2);
  EXPECT_NE(error_of(d).find("one entry per tube"), std::string::npos);

  d = dupont2010_description();
  d.ik_gamma = -1.0;
  EXPECT_NE(error_of(d).find("ik_gamma"), std::string::npos);
}

// Issue 9, defect 6: a section shorter than the break tolerance left a tube out
// of every segment (FK read uninitialised memory); 1e308 lengths or curvatures
// gave NaN tips reported as converged. Validation now refuses them by name.
TEST(Robot, RefusesSectionsTheSolversCannotResolve) {
  RobotDescription d = dupont2010_description();
  d.tubes[2].sections = {section(1e-30, 0.0, 0.21)};
  EXPECT_NE(error_of(d).find("tube 3, section 1: length 1e-30 m is outside the range"),
            std::string::npos)
      << error_of(d);
  d = dupont2010_description();
  d.tubes[2].sections[1].length = 1e308;
  EXPECT_NE(error_of(d).find("tube 3, section 2: length 1e+308 m is outside"), std::string::npos)
      << error_of(d);
  d = dupont2010_description();
  d.tubes[2].sections[1].curvature = 1e308;
  EXPECT_NE(error_of(d).find("tube 3, section 2: curvature 1e+308 1/m is beyond any tube"),
            std::string::npos)
      << error_of(d);
  d = dupont2010_description();
  d.tubes[1].sections[0].bending_stiffness = 1e308;
  EXPECT_NE(error_of(d).find("tube 2, section 1: bending stiffness 1e+308 is outside"),
            std::string::npos)
      << error_of(d);
  d = dupont2010_description();
  d.tubes[2].sections[1].torsional_stiffness = 1e-13;
  EXPECT_NE(error_of(d).find("stiffnesses span more than a factor 1e+12"), std::string::npos)
      << error_of(d);
  // The smallest section the solvers resolve is accepted.
  d = dupont2010_description();
  d.tubes[2].sections.insert(d.tubes[2].sections.begin(), section(1e-9, 0.0, 0.21));
  EXPECT_EQ(error_of(d), "");
}

// Issue 9, defect 6: with one infinite limit the tolerance became infinite and
// the finite limit was not enforced.
TEST(Robot, HalfInfiniteRotationLimitsAreEnforced) {
  RobotDescription d = dupont2010_description();
  d.rotations.resize(3);
  d.rotations[1].lower = -0.5;
  d.rotations[1].upper = std::numeric_limits<double>::infinity();
  d.rotations[2].lower = -std::numeric_limits<double>::infinity();
  d.rotations[2].upper = 0.25;
  Robot r(d);
  const double below[5] = {0.0, -3.0, 0.0, 0.01, -0.05};
  EXPECT_NE(r.check_joints(below, 5).find("theta2 = -3 is outside its limits [-0.5, inf]"),
            std::string::npos)
      << r.check_joints(below, 5);
  const double above[5] = {0.0, 0.0, 0.3, 0.01, -0.05};
  EXPECT_NE(r.check_joints(above, 5).find("theta3 = 0.3 is outside its limits [-inf, 0.25]"),
            std::string::npos)
      << r.check_joints(above, 5);
  const double inside[5] = {0.0, 100.0, -100.0, 0.01, -0.05};
  EXPECT_EQ(r.check_joints(inside, 5), "");
}

// Messages print numbers the same in every locale (they used snprintf("%.10g"),
// which writes "-0,01" under LC_ALL=de_DE.UTF-8, as Qt-based controllers set it).
TEST(RobotLocale, MessagesDoNotDependOnTheLocale) {
  RobotDescription d = dupont2010_description();
  d.tubes[1].sections[0].length = -0.01;
  const Robot r = dupont2010();
  const double q[5] = {0.0, 0.0, 0.0, 0.0625, -0.05};  // l1 above its limit 0.05
  const std::string in_c = error_of(d), joints_in_c = r.check_joints(q, 5);
  ASSERT_NE(in_c.find("got -0.01"), std::string::npos) << in_c;
  ASSERT_NE(joints_in_c.find("0.0625"), std::string::npos) << joints_in_c;
  CommaLocale comma;
  if (!comma.active()) GTEST_SKIP() << comma.reason();
  ASSERT_TRUE(CommaLocale::decimal_comma());
  EXPECT_EQ(error_of(d), in_c);
  EXPECT_EQ(r.check_joints(q, 5), joints_in_c);
}

// --- front plate and coupled limits (issue 12 item 4) -------------------------

namespace {

RobotDescription plate_pair() {
  RobotDescription d;
  d.front_plate = true;
  d.tubes = {tube({section(0.10, 0.0, 1.0), section(0.05, 0.15, 1.0)}),
             tube({section(0.15, 0.0, 0.5), section(0.05, 0.10, 0.5)})};
  d.translations = {translation({0}, false, -0.10, -0.05), translation({1}, false, -0.15, -0.05)};
  return d;
}

}  // namespace

TEST(Robot, FrontPlatePlacesTubesFromThePlate) {
  Robot r(plate_pair());
  EXPECT_TRUE(r.front_plate());
  EXPECT_EQ(r.base_translation(), -1);  // no rigid translation
  EXPECT_EQ(r.num_free_translations(), 2);
  const double q[4] = {0.1, 0.2, -0.07, -0.12};
  TubePlacement p;
  r.place(q, p);
  EXPECT_DOUBLE_EQ(p.l1, 0.0);
  EXPECT_DOUBLE_EQ(p.offset[0], -0.07);
  EXPECT_DOUBLE_EQ(p.offset[1], -0.12);
}

TEST(Robot, FrontPlateValidation) {
  RobotDescription d = plate_pair();
  d.translations[1].relative_to_tube1 = true;
  EXPECT_NE(error_of(d).find("relative_to_tube1 cannot be used"), std::string::npos) << error_of(d);
  d = plate_pair();
  d.translations[0].upper = 0.01;
  EXPECT_NE(error_of(d).find("upper limit 0.01 m is in front of the plate"), std::string::npos) << error_of(d);
  d = plate_pair();
  d.translations[0].lower = -0.3;
  d.translations[1].lower = -0.3;
  EXPECT_NE(error_of(d).find("retracted behind the plate"), std::string::npos) << error_of(d);
}

TEST(Robot, CoupledLimitsAreLinearInequalitiesNamedByJoint) {
  RobotDescription d = plate_pair();
  d.coupled.carriage_spacing = 0.01;
  d.coupled.distal_extension = 0.02;
  Robot r(d);
  ASSERT_EQ(r.coupled_constraints().size(), 2u);
  EXPECT_EQ(r.describe_constraint(0), "l1 - l2 >= 0.01 m (carriage_spacing, tubes 1 and 2)");
  // (l2 + 0.2) - (l1 + 0.15) >= 0.02  <=>  l1 - l2 <= 0.03: written with l1 leading, as a user reads it
  EXPECT_EQ(r.describe_constraint(1), "l1 - l2 <= 0.03 m (distal_extension, tubes 1 and 2)");
  const double ok[4] = {0, 0, -0.07, -0.09};
  EXPECT_EQ(r.check_joints(ok, 4), "");
  const double close[4] = {0, 0, -0.07, -0.075};  // carriages 5 mm apart
  const std::string e = r.check_joints(close, 4);
  EXPECT_NE(e.find("joints l1 = -0.07, l2 = -0.075 violate the coupled limit l1 - l2 >= 0.01 m"),
            std::string::npos) << e;
  EXPECT_EQ(r.check_joints(close, 4, /*enforce_limits=*/false), "");
  const double inside[4] = {0, 0, -0.06, -0.10};  // tube 2 ends 10 mm beyond tube 1 only
  const std::string inside_error = r.check_joints(inside, 4);
  EXPECT_NE(inside_error.find("violate the coupled limit l1 - l2 <= 0.03 m (distal_extension, tubes 1 and 2): "
                              "l1 - l2 is 0.04 m"),
            std::string::npos) << inside_error;
  // Projection: the nearest point satisfying everything.
  double q[4] = {0.0, 0.0, -0.07, -0.075};
  ASSERT_TRUE(r.project_joints(q));
  EXPECT_NEAR(q[2], -0.0675, 1e-12);
  EXPECT_NEAR(q[3], -0.0775, 1e-12);
  EXPECT_EQ(r.check_joints(q, 4), "");
}

TEST(Robot, ContradictoryCoupledLimitsAreRefused) {
  RobotDescription d = plate_pair();
  // Tube 2 must end 0.2 m beyond tube 1 while its carriage stays behind: impossible
  // within the translation limits.
  d.coupled.carriage_spacing = 0.0;
  d.coupled.distal_extension = 0.2;
  const std::string e = error_of(d);
  EXPECT_NE(e.find("joints.coupled: the coupled limits contradict the translation limits"), std::string::npos) << e;
  EXPECT_NE(e.find("l1 in [-0.1, -0.05], l2 in [-0.15, -0.05]"), std::string::npos) << e;
  // Tubes on one carriage are not coupled.
  d.translations = {translation({0, 1}, false, -0.1, -0.05)};
  EXPECT_EQ(error_of(d), "");
  EXPECT_EQ(Robot(d).coupled_constraints().size(), 0u);
}

TEST(Robot, CoupledLimitsWithRelativeCarriages) {
  // niti4-like: l2 relative to tube 1; l_2 = l1 + q, so l1 - l2 = -q.
  RobotDescription d;
  d.tubes = {tube({section(0.1, 0.2, 1.0)}), tube({section(0.2, 0.1, 0.5)})};
  d.translations = {translation({0}, false, 0.0, 0.05), translation({1}, true, -0.1, 0.0)};
  d.coupled.carriage_spacing = 0.01;
  Robot r(d);
  ASSERT_EQ(r.coupled_constraints().size(), 1u);
  EXPECT_EQ(r.describe_constraint(0), "l2 <= -0.01 m (carriage_spacing, tubes 1 and 2)");
}

TEST(Robot, ShippedNiti6) {
  Robot r(shipped_robot("niti6"));
  EXPECT_EQ(r.num_joints(), 6);
  EXPECT_TRUE(r.front_plate());
  EXPECT_EQ(r.coupled_constraints().size(), 4u);
}
