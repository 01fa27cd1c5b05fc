#include "ctrkit/forward_kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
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

double angle_between(const Vec3& a, const Vec3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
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
