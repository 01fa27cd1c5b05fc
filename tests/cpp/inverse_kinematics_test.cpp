#include "ctrkit/inverse_kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ctrkit/forward_kinematics.hpp"
#include "test_models.hpp"
#include "test_robots.hpp"
#include "ticking_clock.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

TEST(InverseKinematics, TheTimeBudgetIsCheckedBeforeEveryEvaluationOnTheInjectedClock) {
  // Each reading of the fake clock advances it by 1000 us; the budget is 1500 us.
  // Readings: the solve's start (0), the check at the top of the first iteration
  // (1000: within), the check before the first trial evaluation (2000: spent). So
  // only the seed is evaluated. Checked once per outer iteration (the old rule), the
  // first iteration would have evaluated its trial points past the budget.
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  TipModelEvaluator ev(m);
  const double q[5] = {0.3, 1.0, 2.0, 0.02, -0.05};
  double out[6];
  ev.joints(q, out, nullptr);
  const double seed[5] = {0.6, 0.7, 2.4, 0.025, -0.045};
  IKSettings s;
  s.max_microseconds = 1500.0;
  InverseKinematics ik(m, s);
  TickingClock clock;
  clock.step = 1000.0;
  ik.set_clock(&clock);
  const IKResult& res = ik.solve(Vec3(out[0], out[1], out[2]), Vec3(out[3], out[4], out[5]), seed);
  EXPECT_EQ(res.status, IKStatus::kBudget);
  EXPECT_EQ(res.evaluations, 1);
  EXPECT_EQ(res.iterations, 0);
  // The same solve without a time budget converges (the budget was the only limit).
  ik.set_budget(50, 0.0);
  EXPECT_EQ(ik.solve(Vec3(out[0], out[1], out[2]), Vec3(out[3], out[4], out[5]), seed).status,
            IKStatus::kConverged);
  // A clock that stands still never ends the solve early.
  clock.step = 0.0;
  ik.set_budget(50, 1500.0);
  EXPECT_EQ(ik.solve(Vec3(out[0], out[1], out[2]), Vec3(out[3], out[4], out[5]), seed).status,
            IKStatus::kConverged);
  ik.set_clock(nullptr);  // back to the steady clock
}

TEST(InverseKinematics, SolvesModelTargetsFromNearbySeeds) {
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  TipModelEvaluator ev(m);
  InverseKinematics ik(m);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(0, 1);
  int converged = 0;
  for (int k = 0; k < 200; ++k) {
    double q[5] = {U(rng) * 6 - 3, U(rng) * 6 - 3, U(rng) * 6 - 3, 0.05 * U(rng), -0.075 + 0.057 * U(rng)};
    double out[6];
    ev.joints(q, out, nullptr);
    double seed[5] = {q[0] + 0.05, q[1] - 0.05, q[2] + 0.05, q[3], q[4]};
    const IKResult& res = ik.solve(Vec3(out[0], out[1], out[2]), Vec3(out[3], out[4], out[5]), seed);
    converged += res.status == IKStatus::kConverged;
    EXPECT_GE(res.q[3], 0.0);
    EXPECT_LE(res.q[3], 0.05);
    EXPECT_GE(res.q[4], -0.075);
    EXPECT_LE(res.q[4], -0.018);
    if (res.status == IKStatus::kConverged) {
      EXPECT_LE(res.position_error, 1e-6);
      EXPECT_LE(res.angle_error, 1e-5);
    }
  }
  EXPECT_GE(converged, 190);
}

TEST(InverseKinematics, InvalidTargetsAndSeedsAreReportedNotSolved) {
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  InverseKinematics ik(m);
  const double seed[5] = {0, 0, 0, 0.02, -0.05};
  EXPECT_EQ(ik.solve(Vec3(NAN, 0, 0), Vec3::UnitZ(), seed).status, IKStatus::kInvalid);
  EXPECT_EQ(ik.solve(Vec3(0, 0, 0.1), Vec3::Zero(), seed).status, IKStatus::kInvalid);
  const double bad_seed[5] = {0, INFINITY, 0, 0.02, -0.05};
  const IKResult& res = ik.solve(Vec3(0, 0, 0.1), Vec3::UnitZ(), bad_seed);
  EXPECT_EQ(res.status, IKStatus::kInvalid);
  for (int j = 0; j < 5; ++j) EXPECT_TRUE(std::isfinite(res.q[j]));
  IKSettings s;
  s.position_tolerance = 0.0;
  EXPECT_THROW(InverseKinematics(m, s), std::invalid_argument);
}

TEST(InverseKinematics, UnreachableTargetGivesFiniteJointsWithinLimits) {
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  InverseKinematics ik(m);
  const double seed[5] = {0, 0, 0, 0.02, -0.05};
  const IKResult& res = ik.solve(Vec3(1.0, 0.0, -1.0), Vec3(0, 0, -1), seed);
  EXPECT_EQ(res.status, IKStatus::kUnreachable);
  for (int j = 0; j < 5; ++j) EXPECT_TRUE(std::isfinite(res.q[j]));
  EXPECT_GE(res.q[3], 0.0);
  EXPECT_LE(res.q[3], 0.05);
  EXPECT_GE(res.q[4], -0.075);
  EXPECT_LE(res.q[4], -0.018);
}

TEST(InverseKinematics, KeepsTheCoupledLimitsWhereTheTargetLiesBeyondThem) {
  // dupont2010 with a carriage spacing between tube 2 (on tube 1's carriage) and
  // tube 3 (its own, relative to tube 1): l3 <= -0.05 m. The targets are the
  // model's tips just beyond it (l3 = -0.049 .. -0.045), solved from just inside
  // (without the limit's rows the IK converges there), and from the target's own
  // joints (outside, already solved: without moving the seed inside first the IK
  // returns it). It may stop on the limit or find another joint solution of the
  // synthetic model, but never cross the limit.
  RobotDescription d = dupont2010_description();
  d.coupled.carriage_spacing = 0.05;
  Robot r(d);
  ASSERT_EQ(r.coupled_constraints().size(), 1u);
  TipModel m = smooth_model(r);
  TipModelEvaluator ev(m);
  InverseKinematics ik(m);
  for (double beyond : {-0.049, -0.047, -0.045}) {
    double q[5] = {0.3, -0.4, 0.5, 0.03, beyond}, out[6];
    ev.joints(q, out, nullptr);
    const Vec3 p(out[0], out[1], out[2]), t(out[3], out[4], out[5]);
    const double inside[5] = {0.3, -0.4, 0.5, 0.03, -0.0505};
    for (const double* seed : {static_cast<const double*>(inside), static_cast<const double*>(q)}) {
      for (bool cold : {false, true}) {
        const IKResult& res = cold ? ik.solve_cold(p, t, seed) : ik.solve(p, t, seed);
        EXPECT_EQ(r.check_joints(res.q, 5), "") << beyond << " " << cold << " " << seed[4];
        EXPECT_LE(res.q[4], -0.05 + 1e-12) << beyond << " " << cold << " " << seed[4];
      }
    }
  }
}

TEST(InverseKinematics, ErrorNeverIncreasesWithMoreIterations) {
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  TipModelEvaluator ev(m);
  double q[5] = {1.0, -2.0, 2.5, 0.04, -0.06}, out[6];
  ev.joints(q, out, nullptr);
  const double seed[5] = {0, 0, 0, 0.025, -0.0465};
  double prev = INFINITY;
  for (int budget = 0; budget < 20; ++budget) {
    IKSettings s;
    s.max_iterations = budget;
    InverseKinematics ik(m, s);
    const IKResult& res = ik.solve(Vec3(out[0], out[1], out[2]), Vec3(out[3], out[4], out[5]), seed);
    const double e = std::hypot(res.position_error, ik.gamma() * res.angle_error);
    EXPECT_LE(e, prev + 1e-15) << budget;
    prev = e;
  }
}

TEST(ExactRefinement, ReachesExactTipsFromPerturbedJoints) {
  Robot r = dupont2010();
  ForwardKinematics fk(r);
  ExactRefinement ex(r);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> U(0, 1);
  for (int k = 0; k < 20; ++k) {
    double q[5] = {U(rng) * 6 - 3, U(rng) * 6 - 3, U(rng) * 6 - 3, 0.05 * U(rng), -0.075 + 0.057 * U(rng)};
    const FKResult target = fk.solve(q);
    double seed[5] = {q[0] + 0.02, q[1] - 0.02, q[2] + 0.02, std::min(q[3] + 0.001, 0.05), q[4]};
    const IKResult& res = ex.solve(target.position(), target.tangent(), seed);
    ASSERT_EQ(res.status, IKStatus::kConverged);
    const FKResult check = fk.solve(res.q);
    EXPECT_LE((check.position() - target.position()).norm(), 1e-6);
    EXPECT_LE(std::acos(std::min(1.0, check.tangent().dot(target.tangent()))), 1e-6);
  }
}
