// The loop's IK strategy on the real-time model (control/cycle_ik.hpp): it
// reaches the model's own tips, the per-cycle budget (not the IKSettings one)
// bounds each call and changes from call to call, out-of-range budgets are
// clamped rather than trusted, and bad targets fail by status, not by throwing.
#include "ctrkit/control/cycle_ik.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "ctrkit/forward_kinematics.hpp"

#include "../test_models.hpp"
#include "../test_robots.hpp"
#include "../ticking_clock.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using namespace ctrkit::testing;

namespace {

struct Target {
  Vec3 p, t;
};

Target tip_of(const TipModel& m, const double* q) {
  TipModelEvaluator ev(m);
  double out[6];
  ev.joints(q, out, nullptr);
  return {Vec3(out[0], out[1], out[2]), Vec3(out[3], out[4], out[5])};
}

}  // namespace

TEST(ModelCycleIK, ReachesTheModelsOwnTipsWithinTheCycleBudget) {
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  ModelCycleIK ik(m);
  EXPECT_STREQ(ik.name(), "model");
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(0, 1);
  IKBudget budget;
  budget.max_evaluations = 50;
  budget.max_microseconds = 0.0;  // no time budget: the result is deterministic
  int converged = 0;
  for (int k = 0; k < 50; ++k) {
    const double q[5] = {U(rng) * 6 - 3, U(rng) * 6 - 3, U(rng) * 6 - 3, 0.01 + 0.03 * U(rng),
                         -0.07 + 0.045 * U(rng)};
    const Target goal = tip_of(m, q);
    const double seed[5] = {q[0] + 0.02, q[1] - 0.02, q[2] + 0.02, q[3] + 0.001, q[4] - 0.001};
    const IKResult& res = ik.solve(goal.p, goal.t, seed, budget);
    if (res.status != IKStatus::kConverged) continue;
    ++converged;
    EXPECT_LE(res.position_error, 1e-6);
    const Target got = tip_of(m, res.q);  // an independent evaluation of the answer
    EXPECT_LE((got.p - goal.p).norm(), 1e-6 + 1e-12);
    EXPECT_LE(std::acos(std::min(1.0, got.t.normalized().dot(goal.t.normalized()))), 1e-5 + 1e-9);
  }
  EXPECT_GE(converged, 48);  // warm-started within a few hundredths of a radian: almost always
}

TEST(ModelCycleIK, ThePerCycleBudgetBoundsEachCallAndIsNotSticky) {
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  IKSettings generous;
  generous.max_iterations = 1000;  // the per-cycle budget overrides this
  ModelCycleIK ik(m, generous);
  const double q[5] = {0.3, 1.0, 2.0, 0.02, -0.05};
  const Target goal = tip_of(m, q);
  const double far[5] = {0.6, 0.7, 2.4, 0.025, -0.045};
  IKBudget one;
  one.max_evaluations = 1;
  one.max_microseconds = 0.0;
  const IKResult& a = ik.solve(goal.p, goal.t, far, one);
  EXPECT_EQ(a.status, IKStatus::kBudget);
  EXPECT_LE(a.iterations, 1);
  const double after_one = a.position_error;
  IKBudget many = one;
  many.max_evaluations = 100;
  const IKResult& b = ik.solve(goal.p, goal.t, far, many);
  EXPECT_EQ(&a, &b);  // one result object, valid until the next call
  EXPECT_EQ(b.status, IKStatus::kConverged);
  EXPECT_LT(b.position_error, after_one);
  EXPECT_LE(b.iterations, 100);
}

TEST(ModelCycleIK, OutOfRangeBudgetsAreClamped) {
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  ModelCycleIK ik(m);
  const double q[5] = {0.3, 1.0, 2.0, 0.02, -0.05};
  const Target goal = tip_of(m, q);
  const double seed[5] = {0.35, 0.95, 2.05, 0.021, -0.049};
  IKBudget none;
  none.max_evaluations = -5;  // as 0: the seed is evaluated, no step is taken
  none.max_microseconds = 0.0;
  const IKResult& z = ik.solve(goal.p, goal.t, seed, none);
  EXPECT_EQ(z.status, IKStatus::kBudget);
  EXPECT_EQ(z.iterations, 0);
  for (int j = 0; j < 5; ++j) EXPECT_DOUBLE_EQ(z.q[j], seed[j]) << j;
  IKBudget negative_time;
  negative_time.max_evaluations = 50;
  negative_time.max_microseconds = -1.0;  // as 0: no time budget (not an exception in the loop)
  const IKResult& t = ik.solve(goal.p, goal.t, seed, negative_time);
  EXPECT_EQ(t.status, IKStatus::kConverged);
  IKBudget huge;
  huge.max_evaluations = std::numeric_limits<int>::max();
  huge.max_microseconds = 0.0;
  EXPECT_EQ(ik.solve(goal.p, goal.t, seed, huge).status, IKStatus::kConverged);
}

TEST(ModelCycleIK, BadTargetsFailByStatus) {
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  ModelCycleIK ik(m);
  const double seed[5] = {0.3, 1.0, 2.0, 0.02, -0.05};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  IKBudget b;
  EXPECT_EQ(ik.solve(Vec3(nan, 0, 0.1), Vec3::UnitZ(), seed, b).status, IKStatus::kInvalid);
  EXPECT_EQ(ik.solve(Vec3(0, 0, 0.1), Vec3::Zero(), seed, b).status, IKStatus::kInvalid);
  const double bad_seed[5] = {nan, 1.0, 2.0, 0.02, -0.05};
  EXPECT_EQ(ik.solve(Vec3(0, 0, 0.1), Vec3::UnitZ(), bad_seed, b).status, IKStatus::kInvalid);
}

// ---------------------------------------------------------------------------
// ExactCycleIK: the exact model's IK as the loop's strategy.

TEST(ExactCycleIK, WarmCyclesFollowAMovingTargetCheckedByAnIndependentFK) {
  // 1 kHz cycles along the exact tips of a joint-space motion (every joint moving),
  // each cycle seeded with the last answer, as the loop does; no time budget, so the
  // run is deterministic. Every answer satisfies the limits and coupled limits and
  // is at or above the loop's stability margin; a converged one puts the tip (by a
  // separate, cold FK solver) within 2e-7 m / 2e-7 rad of the target.
  for (const Robot& r : {dupont2010(), Robot(shipped_robot("niti6")), niti4()}) {
    const int n = r.num_tubes(), nj = r.num_joints();
    ExactCycleIK ik(r);
    EXPECT_STREQ(ik.name(), "exact");
    ForwardKinematics path_fk(r), check_fk(r);
    const std::vector<double> mid = home_joints(r);
    std::vector<double> seed = mid;
    IKBudget budget;
    budget.max_microseconds = 0.0;
    int converged = 0;
    const int cycles = 300;
    for (int k = 0; k < cycles; ++k) {
      std::vector<double> g = mid;
      const double t = 1e-3 * k;
      for (int i = 0; i < n; ++i) g[static_cast<size_t>(i)] += 0.8 * std::sin(2 * M_PI * (0.5 + 0.2 * i) * t);
      for (int j = n; j < nj; ++j) g[static_cast<size_t>(j)] += 0.005 * std::sin(2 * M_PI * 0.7 * t + j);
      r.project_joints(g.data());
      const FKResult& goal = path_fk.solve_warm(g.data());
      ASSERT_TRUE(goal.converged);
      const Vec3 p = goal.position(), tg = goal.tangent();
      const IKResult& res = ik.solve(p, tg, seed.data(), budget);
      ASSERT_NE(res.status, IKStatus::kInvalid);
      EXPECT_TRUE(r.check_joints(res.q, nj).empty()) << r.name() << " cycle " << k << ": " << r.check_joints(res.q, nj);
      EXPECT_GE(ik.ik().last_stability(), ExactCycleIK::kLoopStabilityMargin) << r.name() << " cycle " << k;
      if (res.status == IKStatus::kConverged) {
        ++converged;
        const FKResult& c = check_fk.solve(res.q);
        EXPECT_LT((c.position() - p).norm(), 2e-7) << r.name() << " cycle " << k;
        EXPECT_LT(angle_between(c.tangent(), tg), 2e-7) << r.name() << " cycle " << k;
        EXPECT_GE(c.stability, ExactCycleIK::kLoopStabilityMargin) << r.name() << " cycle " << k;
      }
      for (int j = 0; j < nj; ++j) seed[static_cast<size_t>(j)] = res.q[j];
    }
    EXPECT_GE(converged, cycles - 3) << r.name();
  }
}

namespace {

// dupont2010 along bench_exact_ik's joint-space motion, cycles first..last: its exact
// tips, and the joints that give them. The motion crosses a singular point of the
// five-joint, five-dimensional task at cycle 1302 (the task Jacobian's smallest
// singular value about 3e-6 there, 1.4e-3 at cycle 1200).
struct SingularCrossing {
  std::vector<std::vector<double>> q;
  std::vector<Vec3> p, t;
};

SingularCrossing dupont_singular_crossing(const Robot& r, int first, int last) {
  const int n = r.num_tubes(), nj = r.num_joints();
  SingularCrossing path;
  ForwardKinematics fk(r);
  for (int k = first; k <= last; ++k) {
    const double t = 1e-3 * k;
    std::vector<double> q(static_cast<size_t>(nj));
    for (int i = 0; i < n; ++i) q[static_cast<size_t>(i)] = 1.5 * std::sin(2 * M_PI * (0.1 + 0.05 * i) * t + i);
    for (int j = n; j < nj; ++j) {
      const TranslationJoint& tj = r.description().translations[static_cast<size_t>(j - n)];
      q[static_cast<size_t>(j)] = 0.5 * (tj.lower + tj.upper) +
                                  0.45 * (tj.upper - tj.lower) * std::sin(2 * M_PI * (0.13 + 0.04 * j) * t + 0.5 * j);
    }
    const FKResult& res = fk.solve_warm(q.data());
    path.q.push_back(q);
    path.p.push_back(res.position());
    path.t.push_back(res.tangent());
  }
  return path;
}

// Cycles along the path, each seeded with the last answer; returns the cycles that
// did not converge, and the largest joint distance of a converged answer from the path.
int unconverged_cycles(ExactCycleIK& ik, const SingularCrossing& path, double& max_joint_distance) {
  IKBudget budget;
  budget.max_microseconds = 0.0;  // evaluations alone: deterministic
  std::vector<double> seed = path.q.front();
  int missed = 0;
  max_joint_distance = 0.0;
  for (size_t k = 0; k < path.q.size(); ++k) {
    const IKResult& res = ik.solve(path.p[k], path.t[k], seed.data(), budget);
    if (res.status != IKStatus::kConverged) ++missed;
    else
      for (size_t j = 0; j < seed.size(); ++j)
        max_joint_distance = std::max(max_joint_distance, std::fabs(res.q[j] - path.q[k][j]));
    for (size_t j = 0; j < seed.size(); ++j) seed[j] = res.q[j];
  }
  return missed;
}

}  // namespace

TEST(ExactCycleIK, StaysOnItsBranchThroughASingularPoint) {
  // Seeded from its last answer alone, the IK leaves the singular point on the other
  // branch, which meets l1's lower limit at cycle 1967 while the target's branch stays
  // 2.7 mm above it: from there every cycle stops at that limit, unconverged. The loop's
  // settings start each cycle one step ahead (ExactIKSettings::step_ahead) and stay on
  // the target's own branch.
  const Robot r = dupont2010();
  const SingularCrossing path = dupont_singular_crossing(r, 1150, 2150);
  double distance = 0.0;
  ExactCycleIK ahead(r);
  EXPECT_EQ(unconverged_cycles(ahead, path, distance), 0);
  EXPECT_LT(distance, 1e-4);  // the path's own joints: no other branch
  ExactIKSettings plain = ExactCycleIK::loop_settings();
  plain.step_ahead = false;
  ExactCycleIK from_answer(r, plain);
  EXPECT_GT(unconverged_cycles(from_answer, path, distance), 100);
  EXPECT_GT(distance, 0.5);
}

TEST(ExactCycleIK, SavedStateCarriesTheStepAhead) {
  // The planner simulates the loop from saved IK states: restoring one must continue
  // exactly as the uninterrupted run did, the step ahead included (bit for bit: a
  // restore that lost it would start elsewhere and end elsewhere within the
  // tolerance). Saved after the first cycle (one answer: no step ahead yet) and in
  // the middle (two answers to step from).
  const Robot r = dupont2010();
  const SingularCrossing path = dupont_singular_crossing(r, 1250, 1350);
  const int nj = r.num_joints();
  IKBudget budget;
  budget.max_microseconds = 0.0;
  for (const size_t save_at : {size_t(1), size_t(50)}) {
    ExactCycleIK ik(r);
    std::vector<double> seed = path.q.front(), seed_at_save;
    ExactIKState state;
    std::vector<std::vector<double>> answers;
    for (size_t k = 0; k < path.q.size(); ++k) {
      if (k == save_at) {
        ik.save(state);
        seed_at_save = seed;
      }
      const IKResult& res = ik.solve(path.p[k], path.t[k], seed.data(), budget);
      ASSERT_EQ(res.status, IKStatus::kConverged) << "cycle " << k;
      seed.assign(res.q, res.q + nj);
      if (k >= save_at) answers.push_back(seed);
    }
    ik.restore(state);
    seed = seed_at_save;
    for (size_t k = save_at; k < path.q.size(); ++k) {
      const IKResult& res = ik.solve(path.p[k], path.t[k], seed.data(), budget);
      seed.assign(res.q, res.q + nj);
      EXPECT_EQ(seed, answers[k - save_at]) << "saved at " << save_at << ", cycle " << k;
    }
  }
}

TEST(ExactCycleIK, ATargetBeyondTheCoupledLimitsIsApproachedWithinThem) {
  // niti6: the exact tip of joints with tube 2's carriage 10 mm from tube 1's (the
  // robot requires 20 mm), reached from a feasible start over many cycles: every
  // answer keeps the spacing and the other limits, none claims convergence there.
  Robot r(shipped_robot("niti6"));
  Robot unconstrained = without_coupled_limits(r);
  ForwardKinematics fk(unconstrained);
  const double* goal = kNiti6BeyondSpacing;  // l1 - l2 = 10 mm
  const FKResult& g = fk.solve(goal);
  ASSERT_TRUE(g.converged);
  ASSERT_FALSE(r.check_joints(goal, 6).empty());  // the goal itself violates the coupled limits
  const Vec3 p = g.position(), t = g.tangent();
  ExactCycleIK ik(r);
  std::vector<double> seed = {0.2, 0.5, -1.0, -0.150, -0.175, -0.200};
  r.project_joints(seed.data());
  IKBudget budget;
  budget.max_microseconds = 0.0;
  for (int k = 0; k < 100; ++k) {
    const IKResult& res = ik.solve(p, t, seed.data(), budget);
    ASSERT_NE(res.status, IKStatus::kInvalid);
    EXPECT_TRUE(r.check_joints(res.q, 6).empty()) << "cycle " << k << ": " << r.check_joints(res.q, 6);
    EXPECT_GE(res.q[3] - res.q[4], 0.02 - 1e-12) << "cycle " << k;  // l1 - l2 >= the 20 mm spacing
    if (res.status == IKStatus::kConverged) {
      // Redundancy may reach the tip another way; then it must be within the limits (checked above).
      EXPECT_LE(res.position_error, ik.ik().settings().position_tolerance);
    }
    for (int j = 0; j < 6; ++j) seed[static_cast<size_t>(j)] = res.q[j];
  }
}

TEST(ExactCycleIK, NoCycleCommandsAJointVectorBelowTheStabilityMargin) {
  // twotube: turning the relative angle toward pi lowers the stability measure. A
  // margin between the measure at the start and at the goal: the cycles stop short
  // of the goal, every answer at or above the margin (by an independent FK solve).
  Robot r = twotube();
  ForwardKinematics fk(r), check(r);
  const double start[4] = {0.0, 0.2, 0.02, -0.02};
  const double goal_q[4] = {0.0, 2.9, 0.02, -0.02};
  const FKResult at_start = fk.solve(start);
  const FKResult at_goal = fk.solve(goal_q);
  ASSERT_TRUE(at_start.converged && at_goal.converged);
  ASSERT_GT(at_start.stability, at_goal.stability);
  ExactIKSettings s = ExactCycleIK::loop_settings();
  s.min_stability = 0.5 * (at_start.stability + at_goal.stability);
  ExactCycleIK ik(r, s);
  std::vector<double> seed(start, start + 4);
  IKBudget budget;
  budget.max_microseconds = 0.0;
  bool converged = false;
  for (int k = 0; k < 200; ++k) {
    const IKResult& res = ik.solve(at_goal.position(), at_goal.tangent(), seed.data(), budget);
    ASSERT_NE(res.status, IKStatus::kInvalid);
    const FKResult& c = check.solve(res.q);
    ASSERT_TRUE(c.converged);
    EXPECT_GE(c.stability, s.min_stability - 1e-9) << "cycle " << k;
    converged = converged || res.status == IKStatus::kConverged;
    for (int j = 0; j < 4; ++j) seed[static_cast<size_t>(j)] = res.q[j];
  }
  EXPECT_FALSE(converged);  // the goal lies below the margin
}

TEST(ExactCycleIK, TheCycleTimeBudgetIsCheckedBeforeEveryEvaluationOnAFakeClock) {
  // Each reading of the fake clock advances it by 1000 us; the cycle's budget is
  // 1500 us: the solve's start (0) and the first check (1000) pass, the check before
  // the first trial point (2000) does not. So a cycle evaluates at most its seed
  // (and that seed's Jacobian), and reports kBudget; the budget is per call.
  Robot r(shipped_robot("niti6"));
  ExactCycleIK ik(r);
  TickingClock clock;
  clock.step = 1000.0;
  ik.set_clock(&clock);
  std::vector<double> seed = home_joints(r);
  std::vector<double> goal = seed;
  goal[1] += 0.2;
  goal[4] -= 0.002;
  r.project_joints(goal.data());
  ForwardKinematics fk(r);
  const FKResult& g = fk.solve(goal.data());
  ASSERT_TRUE(g.converged);
  IKBudget tight;
  tight.max_evaluations = 100;
  tight.max_microseconds = 1500.0;
  const IKResult& a = ik.solve(g.position(), g.tangent(), seed.data(), tight);
  EXPECT_EQ(a.status, IKStatus::kBudget);
  EXPECT_LE(a.evaluations, 2);
  EXPECT_EQ(a.iterations, 0);
  EXPECT_TRUE(r.check_joints(a.q, r.num_joints()).empty());
  // The evaluation budget alone (a clock that stands still): 100 evaluations suffice.
  clock.step = 0.0;
  const IKResult& b = ik.solve(g.position(), g.tangent(), seed.data(), tight);
  EXPECT_EQ(b.status, IKStatus::kConverged);
  // And an evaluation budget of 1 with the clock standing: one evaluation, no more.
  IKBudget one;
  one.max_evaluations = 1;
  one.max_microseconds = 0.0;
  const IKResult& c = ik.solve(g.position(), g.tangent(), seed.data(), one);
  EXPECT_LE(c.evaluations, 1);
  ik.set_clock(nullptr);
}

TEST(ModelCycleIK, SaysWhereTheFittedModelIsValid) {
  // The synthetic model is fitted for l3 in [-75, -18] mm (its nodes); the exact IK
  // is valid everywhere.
  Robot r = dupont2010();
  TipModel m = smooth_model(r);
  ModelCycleIK model_ik(m);
  ExactCycleIK exact_ik(r);
  const double inside[5] = {0.3, 1.0, 2.0, 0.02, -0.05};
  const double outside[5] = {0.3, 1.0, 2.0, 0.02, -0.010};
  EXPECT_TRUE(model_ik.in_domain(inside));
  EXPECT_FALSE(model_ik.in_domain(outside));
  EXPECT_EQ(model_ik.in_domain(outside), m.in_domain(outside));
  EXPECT_TRUE(exact_ik.in_domain(outside));
}
