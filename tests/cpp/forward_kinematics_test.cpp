#include "ctrkit/forward_kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

std::vector<std::vector<double>> random_joints(const Robot& r, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<std::vector<double>> out;
  for (int k = 0; k < count; ++k) {
    std::vector<double> q(static_cast<size_t>(r.num_joints()));
    for (int i = 0; i < r.num_tubes(); ++i) q[static_cast<size_t>(i)] = (2 * U(rng) - 1) * M_PI;
    for (size_t j = 0; j < r.description().translations.size(); ++j) {
      const TranslationJoint& t = r.description().translations[j];
      q[static_cast<size_t>(r.num_tubes()) + j] = t.lower + (t.upper - t.lower) * U(rng);
    }
    out.push_back(q);
  }
  return out;
}

}  // namespace

TEST(ForwardKinematics, ConvergesOnRandomConfigurations) {
  // One Newton solve from untwisted tubes (no branch search: its iterations).
  FKSettings single;
  single.cold_search = false;
  for (const Robot& r : {dupont2010(), niti4()}) {
    ForwardKinematics fk(r, single);
    for (const auto& q : random_joints(r, 200, 17)) {
      const FKResult& res = fk.solve(q.data());
      ASSERT_TRUE(res.converged) << r.name();
      EXPECT_LT(res.residual, 1e-10);
      EXPECT_LE(res.iterations, 8) << r.name();
      EXPECT_NEAR(res.tangent().norm(), 1.0, 1e-12);
    }
  }
}

TEST(ForwardKinematics, AlignedTubesNeedNoIteration) {
  Robot r = dupont2010();
  ForwardKinematics fk(r);
  const double q[5] = {0, 0, 0, 0, -0.018};
  const FKResult& res = fk.solve(q);
  EXPECT_TRUE(res.converged);
  EXPECT_EQ(res.iterations, 0);
  EXPECT_NEAR(res.position().y(), 0.0, 1e-15);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(res.twist[i], 0.0, 1e-15);
}

// Rotating all tubes together rotates the tip rigidly about the base z axis;
// translating them together moves it along z (paper eq. 6).
TEST(ForwardKinematics, RigidMotionInvariance) {
  Robot r = dupont2010();
  ForwardKinematics fk(r);
  for (const auto& q : random_joints(r, 30, 3)) {
    const FKResult base = fk.solve(q.data());
    for (double c : {0.4, -2.0, 7.0}) {
      std::vector<double> q2 = q;
      for (int i = 0; i < 3; ++i) q2[static_cast<size_t>(i)] += c;
      q2[3] = q[3] > 0.025 ? q[3] - 0.02 : q[3] + 0.02;
      const FKResult moved = fk.solve(q2.data());
      const Vec3 expected = rot_z(c) * base.position() + Vec3(0, 0, q2[3] - q[3]);
      EXPECT_LT((moved.position() - expected).norm(), 1e-12);
      EXPECT_LT((moved.tip.R - rot_z(c) * base.tip.R).norm(), 1e-11);
    }
  }
}

TEST(ForwardKinematics, RotationsArePeriodic) {
  Robot r = dupont2010();
  ForwardKinematics fk(r);
  const double q[5] = {0.3, 1.0, 2.5, 0.01, -0.05};
  const FKResult a = fk.solve(q);
  const double q2[5] = {0.3 + 2 * M_PI, 1.0 - 4 * M_PI, 2.5 + 6 * M_PI, 0.01, -0.05};
  const FKResult b = fk.solve(q2);
  EXPECT_LT((a.position() - b.position()).norm(), 1e-12);
  // Huge but finite rotations are reduced exactly, not rejected.
  const double q3[5] = {1e8, 1e8, 1e8, 0.0, -0.03};
  EXPECT_TRUE(fk.solve(q3).converged);
}

// Two identical curved tubes at relative angle pi cancel: a straight overlap.
TEST(ForwardKinematics, OpposedIdenticalTubesAreStraight) {
  Robot r = two_arcs(0.12, 0.1, 1.0, 0.12, 0.1, 1.0);
  ForwardKinematics fk(r);
  for (double theta1 : {0.0, 0.8}) {
    const double q[2] = {theta1, theta1 + M_PI};
    const FKResult& res = fk.solve(q);
    ASSERT_TRUE(res.converged);
    EXPECT_NEAR(res.position().x(), 0.0, 1e-13);
    EXPECT_NEAR(res.position().y(), 0.0, 1e-13);
    EXPECT_NEAR(res.position().z(), 0.12, 1e-13);
    EXPECT_NEAR(angle_between(res.tangent(), Vec3::UnitZ()), 0.0, 1e-12);
  }
  // With the inner tube longer, the straight overlap is followed by its own arc.
  Robot r2 = two_arcs(0.08, 0.1, 1.0, 0.12, 0.1, 1.0);
  ForwardKinematics fk2(r2);
  const double q[2] = {0.0, M_PI};
  const FKResult& res = fk2.solve(q);
  const double R = 0.1, L = 0.04;  // the exposed arc, bending toward -x (angle pi)
  EXPECT_NEAR(res.position().x(), -R * (1 - std::cos(L / R)), 1e-13);
  EXPECT_NEAR(res.position().z(), 0.08 + R * std::sin(L / R), 1e-13);
}

// A torsionally very stiff robot approaches the torsionally rigid model, whose
// angles are the joint angles all along: a chain of arcs in closed form.
TEST(ForwardKinematics, TorsionallyStiffLimitIsTheRigidModel) {
  const double L1 = 0.1, R1 = 0.15, L2 = 0.15, R2 = 0.1, k1 = 1.0, k2 = 0.6;
  const double t1 = 0.3, t2 = 2.1;
  // Rigid model: [0, L1] both tubes, then tube 2 alone.
  const double K = k1 + k2;
  const Vec3 u(-(k1 / R1 * std::sin(t1) + k2 / R2 * std::sin(t2)) / K,
               (k1 / R1 * std::cos(t1) + k2 / R2 * std::cos(t2)) / K, 0.0);
  const Vec3 u2(-std::sin(t2) / R2, std::cos(t2) / R2, 0.0);
  const Transform rigid = exp_se3(u * L1, Vec3(0, 0, L1)) *
                          exp_se3(u2 * (L2 - L1), Vec3(0, 0, L2 - L1));
  double prev = 1e9;
  for (double scale : {1e2, 1e3, 1e4, 1e5, 1e6}) {
    Robot r = two_arcs(L1, R1, k1, L2, R2, k2, scale);
    ForwardKinematics fk(r);
    const double q[2] = {t1, t2};
    const FKResult& res = fk.solve(q);
    ASSERT_TRUE(res.converged);
    const double err = (res.position() - rigid.p).norm();
    EXPECT_LT(err, prev / 5.0) << scale;  // error ~ 1 / k_z
    prev = err;
  }
  EXPECT_LT(prev, 2e-8);
}

TEST(ForwardKinematics, WarmAndColdStartsAgree) {
  Robot r = niti4();
  ForwardKinematics cold(r), warm(r);
  auto qs = random_joints(r, 1, 9);
  std::vector<double> q = qs[0];
  warm.solve(q.data());
  for (int k = 0; k < 50; ++k) {
    q[1] += 0.01;
    q[5] += 1e-4;
    const FKResult a = cold.solve(q.data());
    const FKResult& b = warm.solve_warm(q.data());
    ASSERT_TRUE(b.converged);
    EXPECT_LE(b.iterations, 2);
    EXPECT_LE(b.iterations, a.iterations);
    EXPECT_LT((a.position() - b.position()).norm(), 1e-12);
  }
}

TEST(ForwardKinematics, FiniteDifferenceJacobianGivesTheSameAnswer) {
  Robot r = dupont2010();
  FKSettings s;
  s.jacobian = JacobianMethod::kFiniteDifference;
  ForwardKinematics fd(r, s), var(r);
  for (const auto& q : random_joints(r, 40, 21)) {
    const FKResult a = fd.solve(q.data());
    const FKResult& b = var.solve(q.data());
    ASSERT_TRUE(a.converged);
    EXPECT_LT((a.position() - b.position()).norm(), 1e-11);
  }
}

TEST(ForwardKinematics, RejectsNonFiniteJointsAndBadSettings) {
  Robot r = dupont2010();
  ForwardKinematics fk(r);
  const double q[5] = {0, NAN, 0, 0, -0.02};
  EXPECT_THROW(fk.solve(q), std::invalid_argument);
  const double q2[5] = {0, 0, INFINITY, 0, -0.02};
  EXPECT_THROW(fk.solve(q2), std::invalid_argument);
  const double q3[5] = {0, 0, 0, 9.9e307, 9.9e307};  // found by the Python fuzz test
  EXPECT_THROW(fk.solve(q3), std::invalid_argument);
  FKSettings s;
  s.tolerance = 0.0;
  EXPECT_THROW(ForwardKinematics(r, s), std::invalid_argument);
  s = FKSettings();
  s.max_iterations = 0;
  EXPECT_THROW(ForwardKinematics(r, s), std::invalid_argument);
}

TEST(ForwardKinematics, BudgetExhaustionIsReportedNotHidden) {
  Robot r = dupont2010();
  FKSettings s;
  s.max_iterations = 1;
  s.tolerance = 1e-15;
  s.cold_search = false;  // one Newton solve: its budget
  ForwardKinematics fk(r, s);
  const double q[5] = {0.3, 2.0, -2.5, 0.01, -0.07};
  const FKResult& res = fk.solve(q);
  EXPECT_FALSE(res.converged);
  EXPECT_EQ(res.iterations, 1);
  EXPECT_GT(res.residual, 1e-15);
}

// --- front plate (issue 12 item 4) --------------------------------------------

#include "ctrkit/loaded_kinematics.hpp"
#include "ctrkit/shape.hpp"

TEST(FrontPlate, CurvedPartsInFrontEqualTheRobotWithoutPlateShifted) {
  // niti6's curved sections start in front of the plate at every joint vector,
  // so the part behind it is straight in either reading: without the plate, s = 0
  // is tube 1's proximal end and l1 translates the robot rigidly, which must give
  // the same tip for the same joint values (translations are then all measured in
  // the base frame, i.e. from the plate).
  const RobotDescription plate = shipped_robot("niti6");
  RobotDescription shifted = plate;
  shifted.front_plate = false;
  shifted.coupled = CoupledLimits{};
  for (TranslationJoint& t : shifted.translations) t.upper = 0.1;  // no plate: any sign
  const Robot a(plate), b(shifted);
  ASSERT_EQ(b.base_translation(), 0);
  ForwardKinematics fa(a), fb(b);
  int compared = 0;
  for (const std::vector<double>& q : random_joints(a, 600, 7)) {
    if (!a.check_joints(q.data(), a.num_joints()).empty()) continue;  // inside the coupled limits
    const FKResult& ra = fa.solve(q.data());
    const FKResult& rb = fb.solve(q.data());
    ASSERT_TRUE(ra.converged && rb.converged) << q[0] << " " << q[1] << " " << q[2] << " " << q[3] << " " << q[4] << " " << q[5];
    EXPECT_LT((ra.position() - rb.position()).norm(), 1e-9);
    EXPECT_LT(angle_between(ra.tangent(), rb.tangent()), 1e-8);
    ++compared;
  }
  EXPECT_GT(compared, 30);
  // With every curved part in front, pushing all tubes out together by dz is a
  // rigid translation by dz (nothing new bends: the plate straightens nothing).
  std::vector<double> q = {0.3, -0.4, 1.0, -0.15, -0.20, -0.26};
  const Vec3 p0 = fa.solve(q.data()).position();
  for (int j = 3; j < 6; ++j) q[static_cast<size_t>(j)] += 0.01;
  const Vec3 p1 = fa.solve(q.data()).position();
  EXPECT_LT((p1 - p0 - Vec3(0, 0, 0.01)).norm(), 1e-12);
}

TEST(FrontPlate, ACurvedPartBehindThePlateIsStraight) {
  // One tube curved along its whole length L = 0.1 m, radius r = 0.2 m, its
  // proximal end b behind the plate: in front is an arc of length L - b.
  RobotDescription d;
  d.front_plate = true;
  d.tubes = {tube({section(0.10, 0.2, 1.0)})};
  d.translations = {translation({0}, false, -0.08, 0.0)};
  const Robot r(d);
  ForwardKinematics fk(r);
  for (double b : {0.0, 0.03, 0.07}) {
    const double q[2] = {0.0, -b};
    const FKResult& res = fk.solve(q);
    ASSERT_TRUE(res.converged);
    const double a = (0.1 - b) / 0.2;
    const Vec3 expect(0.2 * (1 - std::cos(a)), 0.0, 0.2 * std::sin(a));
    EXPECT_LT((res.position() - expect).norm(), 1e-12) << "b = " << b;
    EXPECT_LT(angle_between(res.tangent(), Vec3(std::sin(a), 0, std::cos(a))), 1e-12);
  }
  // Two tubes: the inner's curved section wholly behind the plate leaves the outer
  // tube's arc, straightened only by the inner's stiffness: curvature k1 kappa1 / (k1 + k2).
  RobotDescription two;
  two.front_plate = true;
  two.tubes = {tube({section(0.05, 0.1, 1.0)}), tube({section(0.10, 0.0, 0.5), section(0.05, 0.05, 0.5)})};
  two.translations = {translation({1}, false, -0.2, 0.0)};
  const Robot r2(two);
  ForwardKinematics fk2(r2);
  const double q3[3] = {0.0, 0.7, -0.15};  // tube 2 spans [-0.15, 0]: curved part [-0.05, 0] behind the plate
  const FKResult& res = fk2.solve(q3);
  ASSERT_TRUE(res.converged);
  // In front only tube 1 (length 0.05, the tip): an arc of curvature 10.
  const double k = 10.0, a = 0.05 * k;
  const Vec3 expect(1 / k * (1 - std::cos(a)), 0.0, 1 / k * std::sin(a));
  EXPECT_LT((res.position() - expect).norm(), 1e-12);
  // Tube 2 at l2 = -0.05: straight inside tube 1 over [0, 0.05] (the arc's curvature
  // is k1 kappa1 / (k1 + k2) = 10 / 1.5), then its own curved part alone over
  // [0.05, 0.1] (curvature 20): two arcs in the x-z plane, no torque anywhere.
  const double q4[3] = {0.0, 0.0, -0.05};
  const FKResult& res4 = fk2.solve(q4);
  ASSERT_TRUE(res4.converged);
  const double k1 = 10.0 / 1.5, a1 = 0.05 * k1, k2 = 20.0, a2 = 0.05 * k2;
  const Vec3 p1(1 / k1 * (1 - std::cos(a1)), 0.0, 1 / k1 * std::sin(a1));
  const double x2 = 1 / k2 * (1 - std::cos(a2)), z2 = 1 / k2 * std::sin(a2);
  const Vec3 p2 = p1 + Vec3(x2 * std::cos(a1) + z2 * std::sin(a1), 0.0, -x2 * std::sin(a1) + z2 * std::cos(a1));
  EXPECT_LT((res4.position() - p2).norm(), 1e-12);
  EXPECT_LT(angle_between(res4.tangent(), Vec3(std::sin(a1 + a2), 0, std::cos(a1 + a2))), 1e-12);
}

TEST(FrontPlate, Tube1TwistsBehindThePlateAsTheClosedFormSays) {
  // Two curved tubes overlapping in front of the plate, tube 1's proximal end a
  // distance b behind it. Behind the plate the tubes are straight, so tube 1's
  // moment is constant there and its angle linear: theta1(-b) = theta1(0) - b m1/kz1,
  // and m1 / kz1 is its twist rate just in front of the plate, where tube 1 is
  // still straight (over [0, 0.02]).
  RobotDescription d;
  d.front_plate = true;
  d.tubes = {tube({section(0.08, 0.0, 1.0), section(0.05, 0.12, 1.0)}),
             tube({section(0.15, 0.0, 0.6), section(0.06, 0.08, 0.6)})};
  d.translations = {translation({0}, false, -0.10, 0.0), translation({1}, false, -0.15, -0.0)};
  const Robot r(d);
  ForwardKinematics fk(r);
  const double b = 0.06;
  const double q[4] = {0.4, 2.0, -b, -0.12};  // curved overlap [0.03, 0.07]
  const FKResult& res = fk.solve(q);
  ASSERT_TRUE(res.converged);
  const Vec3 tip = res.position();
  const std::vector<BackboneFrame> f = backbone_shape(fk, q, {0.0, 0.01});
  const double rate = (f[1].theta[0] - f[0].theta[0]) / 0.01;
  EXPECT_GT(std::fabs(rate), 1e-2);  // the tubes really twist
  EXPECT_NEAR(q[0], f[0].theta[0] - b * rate, 1e-9);
  // The same physics: tube 1 shortened by b with its proximal end at the plate,
  // turned there by theta1(0), gives the same tip; turned by the joint angle it does not.
  RobotDescription cut = d;
  cut.tubes[0].sections[0].length -= b;
  const Robot rc(cut);
  ForwardKinematics fc(rc);
  const double qc[4] = {f[0].theta[0], 2.0, 0.0, -0.12};
  EXPECT_LT((fc.solve(qc).position() - tip).norm(), 1e-9);
  const double qw[4] = {0.4, 2.0, 0.0, -0.12};
  EXPECT_GT((fc.solve(qw).position() - tip).norm(), 1e-4);
}

TEST(FrontPlate, LoadedSolverAtZeroLoadAgrees) {
  const Robot r(shipped_robot("niti6"));
  ForwardKinematics fk(r);
  LoadedForwardKinematics lk(r);
  for (const std::vector<double>& q : random_joints(r, 20, 11)) {
    const FKResult& a = fk.solve(q.data());
    const LoadedFKResult& b = lk.solve(q.data(), TipWrench{});
    ASSERT_TRUE(a.converged && b.converged);
    EXPECT_LT((a.position() - b.position()).norm(), 1e-9);
  }
}

TEST(FrontPlate, Niti6IsSnapFreeInItsLimits) {
  // Every joint vector inside the limits and the coupled limits: the shooting
  // converges and the stability measure (min over s of det X, loads.md) is
  // positive; cold and warm starts agree (one solution, not a branch).
  const Robot r(shipped_robot("niti6"));
  ForwardKinematics fk(r);
  LoadedForwardKinematics lk(r);
  LoadedDerivatives d;
  double lowest = INFINITY;
  int checked = 0;
  for (const std::vector<double>& q : random_joints(r, 4000, 21)) {
    if (!r.check_joints(q.data(), r.num_joints()).empty()) continue;
    const LoadedFKResult& s = lk.solve(q.data(), TipWrench{});
    ASSERT_TRUE(s.converged);
    lk.derivatives(kStability, d);
    lowest = std::min(lowest, d.stability);
    const Vec3 cold = fk.solve(q.data()).position();
    const FKResult& other = fk.solve(q.data(), s.twist);
    EXPECT_LT((other.position() - cold).norm(), 1e-9);
    ++checked;
  }
  EXPECT_GT(checked, 300);
  EXPECT_GT(lowest, 0.1) << "lowest stability " << lowest;
  std::printf("niti6: %d joint vectors, lowest stability %.3f\n", checked, lowest);
}
