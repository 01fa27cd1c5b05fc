#include "ctrkit/exact_ik.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/loaded_kinematics.hpp"
#include "test_meshes.hpp"
#include "test_robots.hpp"
#include "ticking_clock.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

// Random joints inside the limits and the coupled limits (rejection).
std::vector<double> random_q(const Robot& r, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int n = r.num_tubes(), nj = r.num_joints();
  std::vector<double> q(static_cast<size_t>(nj));
  for (int tries = 0; tries < 10000; ++tries) {
    for (int i = 0; i < n; ++i) q[static_cast<size_t>(i)] = (2 * U(rng) - 1) * M_PI;
    for (int j = n; j < nj; ++j) {
      const TranslationJoint& t = r.description().translations[static_cast<size_t>(j - n)];
      q[static_cast<size_t>(j)] = t.lower + (t.upper - t.lower) * U(rng);
    }
    if (r.check_joints(q.data(), nj).empty()) return q;
  }
  ADD_FAILURE() << "no joint vector inside the limits";
  return q;
}

}  // namespace

TEST(ExactIK, ReachesTipsOfNearbyJointsCheckedByAnIndependentFK) {
  // Independent check: the unloaded shooting solver (ForwardKinematics), not the
  // loaded one the IK uses.
  for (const Robot& r : {dupont2010(), Robot(shipped_robot("niti6")), niti4()}) {
    ExactIK ik(r);
    ForwardKinematics fk(r);
    std::mt19937 rng(5);
    std::normal_distribution<double> N(0.0, 1.0);
    const int nj = r.num_joints(), n = r.num_tubes();
    int converged = 0;
    for (int k = 0; k < 40; ++k) {
      const std::vector<double> goal = random_q(r, rng);
      const FKResult& g = fk.solve(goal.data());
      ASSERT_TRUE(g.converged);
      const Vec3 p = g.position(), t = g.tangent();
      std::vector<double> seed = goal;
      for (int j = 0; j < nj; ++j) seed[static_cast<size_t>(j)] += (j < n ? 0.05 : 0.002) * N(rng);
      const IKResult& res = ik.solve(p, t, seed.data());
      EXPECT_TRUE(r.check_joints(res.q, nj).empty()) << r.check_joints(res.q, nj);
      if (res.status != IKStatus::kConverged) continue;
      ++converged;
      const FKResult& check = fk.solve(res.q);
      EXPECT_LT((check.position() - p).norm(), 2e-7) << r.name();
      EXPECT_LT(angle_between(check.tangent(), t), 2e-7) << r.name();
      EXPECT_LE(res.evaluations, ik.settings().max_evaluations);
    }
    EXPECT_GE(converged, 38) << r.name();
  }
}

TEST(ExactIK, TheJacobianIsExactQuadraticConvergence) {
  // From a seed close to a solution, Gauss-Newton with the exact Jacobian
  // converges quadratically: a few evaluations reach 1e-10 m.
  Robot r = dupont2010();
  ExactIKSettings s;
  s.position_tolerance = 1e-10;
  s.angle_tolerance = 1e-10;
  s.initial_damping = 1e-12;
  ExactIK ik(r, s);
  ForwardKinematics fk(r);
  const double goal[5] = {0.3, -0.8, 1.7, 0.02, -0.04};
  const FKResult& g = fk.solve(goal);
  double seed[5] = {0.3 + 1e-3, -0.8 - 1e-3, 1.7 + 2e-3, 0.02 - 1e-4, -0.04 + 1e-4};
  const IKResult& res = ik.solve(g.position(), g.tangent(), seed);
  EXPECT_EQ(res.status, IKStatus::kConverged);
  EXPECT_LE(res.evaluations, 5);
}

TEST(ExactIK, EveryIterateRespectsLimitsAndCoupledLimits) {
  // niti6: a target reached only with tube 2's carriage closer than 20 mm to
  // tube 1's: the IK stops on the coupled limit, reports unreachable, and its
  // joints satisfy every limit.
  Robot r(shipped_robot("niti6"));
  Robot unconstrained = without_coupled_limits(r);
  ForwardKinematics fk(unconstrained);
  const double* goal = kNiti6BeyondSpacing;  // l1 - l2 = 10 mm
  const FKResult& g = fk.solve(goal);
  ASSERT_TRUE(g.converged);
  ExactIK ik(r);
  std::vector<double> seed = home_joints(r);
  const IKResult& res = ik.solve_cold(g.position(), g.tangent(), seed.data());
  EXPECT_TRUE(r.check_joints(res.q, 6).empty()) << r.check_joints(res.q, 6);
  // The same target without the coupled limits is reached.
  ExactIK ik_free(unconstrained);
  const IKResult& res_free = ik_free.solve(g.position(), g.tangent(), goal);
  EXPECT_EQ(res_free.status, IKStatus::kConverged);
  if (res.status == IKStatus::kConverged) {
    // Another joint vector reaches it within the coupled limits (redundancy): fine,
    // but then it must be a different one.
    EXPECT_GE(res.q[3] - res.q[4], 0.02 - 1e-12);
  } else {
    EXPECT_GT(res.position_error + ik.gamma() * res.angle_error, 1e-7);
  }
}

TEST(ExactIK, BudgetIsCountedInEvaluations) {
  Robot r = niti4();
  ExactIKSettings s;
  s.max_evaluations = 3;
  ExactIK ik(r, s);
  std::vector<double> seed = home_joints(r);
  ForwardKinematics fk(r);
  std::vector<double> goal = seed;
  goal[1] += 1.0;
  goal[2] -= 1.5;
  goal[5] -= 0.01;
  const FKResult& g = fk.solve(goal.data());
  const IKResult& res = ik.solve(g.position(), g.tangent(), seed.data());
  EXPECT_LE(res.evaluations, 3);
  EXPECT_EQ(res.status, IKStatus::kBudget);
  ik.set_budget(200, 0.0);
  const IKResult& more = ik.solve(g.position(), g.tangent(), seed.data());
  EXPECT_EQ(more.status, IKStatus::kConverged);
  EXPECT_GT(more.evaluations, 3);
}

TEST(ExactIK, NeverAcceptsAnIterateBelowTheStabilityMargin) {
  Robot r = twotube();
  ForwardKinematics fk(r);
  // Measure along a path: the stability of the relative angle pi (least stable).
  ExactIKSettings probe;
  probe.min_stability = -1e300;  // compute, accept everything
  ExactIK measure(r, probe);
  const double seed[4] = {0.0, 0.2, 0.02, -0.02};
  const double goal[4] = {0.0, 2.9, 0.02, -0.02};
  const FKResult g = fk.solve(goal);  // copies: the solvers reuse their results
  const IKResult free_res = measure.solve(g.position(), g.tangent(), seed);
  ASSERT_EQ(free_res.status, IKStatus::kConverged);
  const double at_goal = measure.last_stability();
  const FKResult at = fk.solve(seed);
  measure.solve(at.position(), at.tangent(), seed);
  const double at_seed = measure.last_stability();
  ASSERT_GT(at_seed, at_goal);  // turning toward pi lowers the measure
  ExactIKSettings s;
  s.min_stability = 0.5 * (at_seed + at_goal);
  ExactIK ik(r, s);
  const IKResult& res = ik.solve(g.position(), g.tangent(), seed);
  EXPECT_NE(res.status, IKStatus::kConverged) << at_seed << " " << at_goal << " " << ik.last_stability() << " q " << res.q[0] << " " << res.q[1] << " " << res.q[2] << " " << res.q[3] << " free " << free_res.q[0] << " " << free_res.q[1];
  EXPECT_GE(ik.last_stability(), s.min_stability);
}

TEST(ExactIK, ColdStartsReachRandomTargets) {
  for (const Robot& r : {dupont2010(), Robot(shipped_robot("niti6"))}) {
    ExactIKSettings s;
    s.max_evaluations = 400;
    ExactIK ik(r, s);
    ForwardKinematics fk(r);
    std::mt19937 rng(9);
    const std::vector<double> home = home_joints(r);
    int converged = 0;
    const int count = 30;
    for (int k = 0; k < count; ++k) {
      const std::vector<double> goal = random_q(r, rng);
      const FKResult& g = fk.solve(goal.data());
      const IKResult& res = ik.solve_cold(g.position(), g.tangent(), home.data());
      if (res.status == IKStatus::kConverged) ++converged;
      EXPECT_TRUE(r.check_joints(res.q, r.num_joints()).empty());
    }
    EXPECT_GE(converged, count - 1) << r.name();
  }
}

TEST(ExactIK, BadInputIsInvalidNotACrash) {
  Robot r = dupont2010();
  ExactIK ik(r);
  const double seed[5] = {0, 0, 0, 0.01, -0.03};
  EXPECT_EQ(ik.solve(Vec3(NAN, 0, 0), Vec3::UnitZ(), seed).status, IKStatus::kInvalid);
  EXPECT_EQ(ik.solve(Vec3(0, 0, 0.1), Vec3::Zero(), seed).status, IKStatus::kInvalid);
  const double bad[5] = {0, NAN, 0, 0.01, -0.03};
  EXPECT_EQ(ik.solve(Vec3(0, 0, 0.1), Vec3::UnitZ(), bad).status, IKStatus::kInvalid);
  ExactIKSettings s;
  s.max_evaluations = 0;
  EXPECT_THROW(ExactIK(r, s), std::invalid_argument);
}

TEST(ExactIK, AdoptedUnloadedSolutionHasTheLoadedSolversDerivatives) {
  // The IK differentiates the unloaded shooting's solution through
  // LoadedForwardKinematics::adopt_unloaded: the same Jacobian and stability as a
  // loaded solve at zero load, and the Jacobian agrees with central differences.
  for (const Robot& r : {dupont2010(), Robot(shipped_robot("niti6"))}) {
    const int nj = r.num_joints(), n = r.num_tubes();
    std::mt19937 rng(17);
    const std::vector<double> q = random_q(r, rng);
    LoadedForwardKinematics solved(r), adopted(r);
    solved.solve(q.data(), TipWrench{});
    LoadedDerivatives a, b;
    solved.derivatives(kJointJacobian | kStability, a);
    ForwardKinematics fk(r);
    const FKResult& u = fk.solve(q.data());
    double psi[kMaxTubes];
    for (int i = 0; i < n; ++i) psi[i] = fk.psi()[i] + u.rotation;
    const int tip = fk.tip_solver().segments().tip_tube();
    adopted.adopt_unloaded(q.data(), psi, u.tip.R * rot_z(-psi[tip]), u.tip);
    adopted.derivatives(kJointJacobian | kStability, b);
    for (int k = 0; k < 6 * nj; ++k) EXPECT_NEAR(a.joint_jacobian[k], b.joint_jacobian[k], 1e-7) << r.name() << " " << k;
    EXPECT_NEAR(a.stability, b.stability, 1e-7);
    // Central differences of the tip position (rows 0-2).
    for (int j = 0; j < nj; ++j) {
      const double h = j < n ? 1e-6 : 1e-7;
      std::vector<double> qp = q, qm = q;
      qp[static_cast<size_t>(j)] += h;
      qm[static_cast<size_t>(j)] -= h;
      const Vec3 pp = fk.solve(qp.data()).position();
      const Vec3 pm = fk.solve(qm.data()).position();
      const Vec3 d = (pp - pm) / (2 * h);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(b.joint_jacobian[k * nj + j], d[k], 2e-5) << r.name() << " joint " << j;
    }
  }
}

TEST(ExactIK, WarmSolvesWithSecantUpdatesReachTheExactTipWithFewJacobianPasses) {
  // Along a moving target (the exact tips of a joint-space path, 1 kHz steps of a
  // brisk motion), each warm solve starts from the last answer: with Broyden
  // updates most solves need no derivative pass, and every answer is checked by
  // an independent FK solve (a fresh solver, cold). Without secant updates the
  // same answers need a Jacobian pass at every accepted point.
  for (const Robot& r : {dupont2010(), Robot(shipped_robot("niti6")), niti4()}) {
    const int n = r.num_tubes(), nj = r.num_joints();
    std::vector<double> q = home_joints(r);
    ExactIKSettings with, without;
    without.secant_updates = false;
    ExactIK secant(r, with), analytic(r, without);
    ForwardKinematics path_fk(r), check_fk(r);
    std::vector<double> seed_s = q, seed_a = q;
    int jac_s = 0, jac_a = 0, converged_s = 0, converged_a = 0, evals_s = 0;
    const int steps = 200;
    for (int k = 0; k < steps; ++k) {
      std::vector<double> g = q;
      for (int i = 0; i < n; ++i) g[static_cast<size_t>(i)] += 0.5 * std::sin(0.02 * k + i);
      for (int j = n; j < nj; ++j) g[static_cast<size_t>(j)] += 0.004 * std::sin(0.015 * k + j);
      r.project_joints(g.data());
      const FKResult& t = path_fk.solve_warm(g.data());
      ASSERT_TRUE(t.converged);
      const Vec3 p = t.position(), tg = t.tangent();
      const IKResult& a = secant.solve(p, tg, seed_s.data());
      jac_s += a.jacobians;
      evals_s += a.evaluations;
      EXPECT_TRUE(r.check_joints(a.q, nj).empty()) << r.name();
      if (a.status == IKStatus::kConverged) {
        ++converged_s;
        const FKResult& c = check_fk.solve(a.q);  // cold: independent of the IK's warm state
        EXPECT_LT((c.position() - p).norm(), 2e-7) << r.name() << " step " << k;
        EXPECT_LT(angle_between(c.tangent(), tg), 2e-7) << r.name() << " step " << k;
      }
      seed_s.assign(a.q, a.q + nj);
      const IKResult& b = analytic.solve(p, tg, seed_a.data());
      jac_a += b.jacobians;
      converged_a += b.status == IKStatus::kConverged;
      seed_a.assign(b.q, b.q + nj);
    }
    EXPECT_GE(converged_s, steps - 2) << r.name();
    EXPECT_GE(converged_a, steps - 2) << r.name();
    EXPECT_LT(jac_s, steps / 4) << r.name() << ": Jacobian passes with secant updates";
    EXPECT_GE(jac_a, steps - 2) << r.name() << ": Jacobian passes without";
    EXPECT_LE(evals_s, 4 * steps) << r.name();
  }
}

TEST(ExactIK, ALocalMinimumAboveTheToleranceEndsTheSolveEarly) {
  // A target beyond reach (1 m away): the solve ends as unreachable once the
  // Gauss-Newton forecast promises no progress, long before its budget.
  Robot r = dupont2010();
  ExactIKSettings s;
  s.max_evaluations = 200;
  ExactIK ik(r, s);
  const std::vector<double> seed = home_joints(r);
  const IKResult& res = ik.solve(Vec3(0.0, 0.0, 1.2), Vec3::UnitZ(), seed.data());
  EXPECT_EQ(res.status, IKStatus::kUnreachable);
  EXPECT_LT(res.evaluations, 100);
  EXPECT_TRUE(r.check_joints(res.q, r.num_joints()).empty());
}

TEST(ExactIK, TheTimeBudgetIsCheckedBeforeEveryEvaluationOnTheInjectedClock) {
  // A fake clock that advances by 1000 us at every reading, budget 1500 us: the
  // start (0), the first iteration's check (1000), the check before the first trial
  // evaluation (2000: spent). From a seed that is not the last answer, only the seed
  // is evaluated (and its Jacobian pass, checked at 1000 us... which is within).
  TickingClock clock(1000.0);
  Robot r = niti4();
  ExactIKSettings s;
  s.max_microseconds = 1500.0;
  ExactIK ik(r, s);
  ik.set_clock(&clock);
  std::vector<double> seed = home_joints(r);
  ForwardKinematics fk(r);
  std::vector<double> goal = seed;
  goal[1] += 0.3;
  goal[5] -= 0.003;
  const FKResult& g = fk.solve(goal.data());
  const IKResult& res = ik.solve(g.position(), g.tangent(), seed.data());
  EXPECT_EQ(res.status, IKStatus::kBudget);
  EXPECT_LE(res.evaluations, 2);  // the seed's FK and at most its Jacobian pass; no trial point
  EXPECT_EQ(res.iterations, 0);
  clock.step = 0.0;  // a clock that stands still: the evaluation budget alone
  const IKResult& more = ik.solve(g.position(), g.tangent(), seed.data());
  EXPECT_EQ(more.status, IKStatus::kConverged);
}

namespace {

// The clearance kept in the tests' niti6 lumen (test_meshes.hpp), here with its exact
// distances (no grid).
constexpr double kMargin = 3e-4;

ExactIKSettings anatomy_settings(int max_evaluations = 1000) {
  ExactIKSettings s;
  s.max_evaluations = max_evaluations;
  s.clearance = kMargin;
  return s;
}

ClearanceSettings exact_distances() {
  ClearanceSettings c;
  c.exact = true;
  return c;
}

}  // namespace

TEST(ExactIKAnatomy, ThePlainAnswerGoesThroughTheWallTheClearOneKeepsTheClearance) {
  const Robot r(shipped_robot("niti6"));
  const auto lumen = niti6_lumen(r, false);
  ForwardKinematics fk(r);
  const FKResult g = fk.solve(kNiti6LumenJoints);
  const std::vector<double> home = home_joints(r);
  ExactIK plain(r, anatomy_settings());
  const IKResult p = plain.solve_cold(g.position(), g.tangent(), home.data());
  ASSERT_EQ(p.status, IKStatus::kConverged);
  ASSERT_TRUE(fk.solve(p.q).converged);
  EXPECT_LT(brute_force_clearance(r, *lumen, fk, p.q, 2e-4), -1e-3);  // through the wall
  // Cold from the home (34 mm through the wall), and warm from the plain answer:
  // the start is moved clear first.
  for (const bool cold : {true, false}) {
    ExactIK ik(r, anatomy_settings());
    ik.set_anatomy(lumen, exact_distances());
    const IKResult res = cold ? ik.solve_cold(g.position(), g.tangent(), home.data())
                              : ik.solve(g.position(), g.tangent(), p.q);
    ASSERT_EQ(res.status, IKStatus::kConverged) << cold;
    EXPECT_LE(res.position_error, 1e-7);
    EXPECT_LE(res.angle_error, 1e-7);
    ASSERT_TRUE(fk.solve(res.q).converged);
    const double brute = brute_force_clearance(r, *lumen, fk, res.q, 2e-4);
    EXPECT_GE(brute, kMargin - 2e-6) << cold;
    EXPECT_NEAR(ik.last_clearance().clearance, brute, 2e-5);
    EXPECT_TRUE(r.check_joints(res.q, 6).empty());
  }
}

TEST(ExactIKAnatomy, EveryIterateKeepsTheClearance) {
  // The answer after every budget is the last accepted iterate: each is clear. Two
  // targets from the lumen's joints: one reached clear, one whose own joints are
  // 0.7 mm through the wall (the IK slides along it and stops 1 mm short).
  const Robot r(shipped_robot("niti6"));
  const auto lumen = niti6_lumen(r, false);
  ForwardKinematics fk(r);
  int converged = 0, stopped = 0;
  for (const double turn : {0.1, 0.2}) {
    double q1[6];
    for (int j = 0; j < 6; ++j) q1[j] = kNiti6LumenJoints[j];
    q1[1] += turn;
    q1[5] += turn == 0.1 ? 0.002 : 0.0;
    const FKResult g = fk.solve(q1);
    // Budgets from one evaluation to 30, denser where each adds an iterate.
    for (const int budget : {1, 2, 3, 4, 5, 6, 8, 10, 13, 17, 22, 30}) {
      ExactIK ik(r, anatomy_settings(budget));
      ik.set_anatomy(lumen, exact_distances());
      const IKResult res = ik.solve(g.position(), g.tangent(), kNiti6LumenJoints);
      ASSERT_TRUE(fk.solve(res.q).converged);
      EXPECT_GE(brute_force_clearance(r, *lumen, fk, res.q, 1e-3), kMargin - 2e-6) << turn << " " << budget;
      converged += res.status == IKStatus::kConverged;
      stopped += res.status == IKStatus::kUnreachable && res.position_error > 5e-4;
    }
  }
  EXPECT_GT(converged, 0);
  EXPECT_GT(stopped, 0);
}

TEST(ExactIKAnatomy, ATargetOnlyReachedThroughTheWallEndsClearAndClosest) {
  const Robot r(shipped_robot("niti6"));
  const auto lumen = niti6_lumen(r, false);
  ForwardKinematics fk(r);
  const FKResult g = fk.solve(kNiti6LumenJoints);
  // The robot turned about z by 0.5 rad: a tip 14 mm beside the lumen's end.
  double turned[6];
  for (int j = 0; j < 6; ++j) turned[j] = kNiti6LumenJoints[j] + (j < 3 ? 0.5 : 0.0);
  const FKResult t = fk.solve(turned);
  const Vec3 target = t.position();
  ASSERT_LT(lumen->exact(target).distance, -5e-3);
  ExactIK plain(r, anatomy_settings());
  ASSERT_EQ(plain.solve(target, t.tangent(), kNiti6LumenJoints).status, IKStatus::kConverged);
  ExactIK ik(r, anatomy_settings(400));
  ik.set_anatomy(lumen, exact_distances());
  const IKResult res = ik.solve(target, t.tangent(), kNiti6LumenJoints);
  EXPECT_NE(res.status, IKStatus::kConverged);
  EXPECT_GT(res.position_error, 4e-3);  // the tip stays in the lumen
  ASSERT_TRUE(fk.solve(res.q).converged);
  EXPECT_GE(brute_force_clearance(r, *lumen, fk, res.q, 2e-4), kMargin - 2e-6);
  EXPECT_GE(ik.last_clearance().clearance, kMargin);
}

TEST(ExactIKNullSpace, TheClearanceWeightRaisesTheClearanceWithTheTaskKept) {
  const Robot r(shipped_robot("niti6"));
  const auto lumen = niti6_lumen(r, false);
  ForwardKinematics fk(r);
  const FKResult g = fk.solve(kNiti6LumenJoints);
  const std::vector<double> home = home_joints(r);
  double before = 0.0, after = 0.0;
  for (const int steps : {0, 20}) {
    ExactIKSettings s = anatomy_settings();
    s.null_space.max_steps = steps;
    s.null_space.stability_weight = s.null_space.limits_weight = 0.0;
    ExactIK ik(r, s);
    ik.set_anatomy(lumen, exact_distances());
    const IKResult res = ik.solve_cold(g.position(), g.tangent(), home.data());
    ASSERT_EQ(res.status, IKStatus::kConverged);
    EXPECT_LE(res.position_error, 1e-7);
    EXPECT_LE(res.angle_error, 1e-7);
    ASSERT_TRUE(fk.solve(res.q).converged);
    (steps == 0 ? before : after) = brute_force_clearance(r, *lumen, fk, res.q, 2e-4);
    if (steps > 0) {
      EXPECT_GT(ik.last_null_space().steps, 0);
      EXPECT_LT(ik.last_null_space().clearance_term_after, ik.last_null_space().clearance_term_before);
    }
  }
  // The plain anatomy IK stops near the margin; the null space takes the backbone
  // toward the comfort distance (2 mm above the margin; the lumen allows 3.3 mm).
  EXPECT_LT(before, kMargin + 5e-4);
  EXPECT_GT(after, before + 1e-3);
}

TEST(ExactIKNullSpace, TheStabilityWeightRaisesTheStabilityMeasure) {
  // twotube, position only (4 joints, 3 task dimensions): near the relative angle
  // pi the measure is below its comfort 0.5; the null space raises it.
  const Robot r = twotube();
  const double q[4] = {0.0, 3.1, 0.02, -0.02};
  ForwardKinematics fk(r);
  const FKResult g = fk.solve(q);
  ASSERT_LT(g.stability, 0.49);
  ExactIKSettings s;
  s.null_space.max_steps = 30;
  s.null_space.clearance_weight = s.null_space.limits_weight = 0.0;
  ExactIK ik(r, s);
  ik.set_position_only(true);
  const IKResult& res = ik.solve(g.position(), Vec3::UnitZ(), q);
  ASSERT_EQ(res.status, IKStatus::kConverged);
  EXPECT_LE(res.position_error, 1e-7);
  EXPECT_GE(ik.last_stability(), 0.5 - 1e-3);
  EXPECT_NEAR(fk.solve(res.q).stability, ik.last_stability(), 1e-12);
  EXPECT_LE((fk.solve(res.q).position() - g.position()).norm(), 1e-7);
  // With the default weights the joint-limit term gives way to it.
  ExactIKSettings d;
  d.null_space.max_steps = 30;
  ExactIK both(r, d);
  both.set_position_only(true);
  both.solve(g.position(), Vec3::UnitZ(), q);
  EXPECT_GT(both.last_stability(), g.stability + 5e-3);
  EXPECT_GT(both.last_null_space().limits_term_after, both.last_null_space().limits_term_before);
}

TEST(ExactIKNullSpace, TheLimitsWeightMovesTheJointsTowardMidRange) {
  const Robot r(shipped_robot("niti6"));
  // Translations 10, 30 and 50 mm below mid-range, off the coupled limits (where the
  // null space would be blocked: its direction is mostly rotations).
  const double q[6] = {0.0, 2.0, -1.0, -0.19, -0.23, -0.27};
  ForwardKinematics fk(r);
  const FKResult g = fk.solve(q);
  ASSERT_TRUE(g.converged);
  ExactIKSettings s;
  s.null_space.max_steps = 40;
  ExactIK ik(r, s);
  const IKResult& res = ik.solve(g.position(), g.tangent(), q);
  ASSERT_EQ(res.status, IKStatus::kConverged);
  EXPECT_LE(res.position_error, 1e-7);
  EXPECT_LE(res.angle_error, 1e-7);
  const NullSpaceReport& n = ik.last_null_space();
  EXPECT_LT(n.limits_term_after, 0.5 * n.limits_term_before);
  EXPECT_TRUE(r.check_joints(res.q, 6).empty());
}

TEST(ExactIKNullSpace, APositionOnlyTargetFreesTheTangent) {
  const Robot r(shipped_robot("niti6"));
  const auto lumen = niti6_lumen(r, false);
  ForwardKinematics fk(r);
  const FKResult g = fk.solve(kNiti6LumenJoints);
  ExactIKSettings s = anatomy_settings();
  s.null_space.max_steps = 30;
  ExactIK ik(r, s);
  ik.set_anatomy(lumen, exact_distances());
  ik.set_position_only(true);
  const Vec3 any_tangent(1.0, 0.0, 0.0);  // ignored
  const IKResult& res = ik.solve(g.position(), any_tangent, kNiti6LumenJoints);
  ASSERT_EQ(res.status, IKStatus::kConverged);
  EXPECT_LE(res.position_error, 1e-7);
  EXPECT_GT(res.angle_error, 0.1);  // the tangent was not asked for
  ASSERT_TRUE(fk.solve(res.q).converged);
  EXPECT_GE(brute_force_clearance(r, *lumen, fk, res.q, 2e-4), kMargin + 1e-3);
  // Five joints and a position and tangent: nothing to spare, no step.
  ExactIKSettings d;
  d.null_space.max_steps = 30;
  const Robot rd = dupont2010();
  ExactIK pose(rd, d);
  ForwardKinematics fd(rd);
  const std::vector<double> hd = home_joints(rd);
  const FKResult gd = fd.solve(hd.data());
  ASSERT_EQ(pose.solve(gd.position(), gd.tangent(), hd.data()).status, IKStatus::kConverged);
  EXPECT_EQ(pose.last_null_space().steps, 0);
  EXPECT_EQ(pose.last_null_space().evaluations, 0);
}

TEST(ExactIKNullSpace, BadSettingsAreRefused) {
  const Robot r(shipped_robot("niti6"));
  ExactIKSettings s;
  s.null_space.comfort_clearance = 2 * s.clearance_activation;
  EXPECT_THROW(ExactIK(r, s), std::invalid_argument);
  s = ExactIKSettings();
  s.null_space.stability_weight = -1.0;
  EXPECT_THROW(ExactIK(r, s), std::invalid_argument);
  s = ExactIKSettings();
  s.clearance = -1e-3;
  EXPECT_THROW(ExactIK(r, s), std::invalid_argument);
  ExactIK ik(r);
  EXPECT_THROW(ik.set_anatomy(niti6_lumen(r, false)), std::invalid_argument);  // no grid built, exact not asked
}
