// The loop's IK strategy on the real-time model (control/cycle_ik.hpp): it
// reaches the model's own tips, the per-cycle budget (not the IKSettings one)
// bounds each call and changes from call to call, out-of-range budgets are
// clamped rather than trusted, and bad targets fail by status, not by throwing.
#include "ctrkit/control/cycle_ik.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "../test_models.hpp"
#include "../test_robots.hpp"

using namespace ctrkit;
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
  budget.max_iterations = 50;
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
  one.max_iterations = 1;
  one.max_microseconds = 0.0;
  const IKResult& a = ik.solve(goal.p, goal.t, far, one);
  EXPECT_EQ(a.status, IKStatus::kBudget);
  EXPECT_LE(a.iterations, 1);
  const double after_one = a.position_error;
  IKBudget many = one;
  many.max_iterations = 100;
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
  none.max_iterations = -5;  // as 0: the seed is evaluated, no step is taken
  none.max_microseconds = 0.0;
  const IKResult& z = ik.solve(goal.p, goal.t, seed, none);
  EXPECT_EQ(z.status, IKStatus::kBudget);
  EXPECT_EQ(z.iterations, 0);
  for (int j = 0; j < 5; ++j) EXPECT_DOUBLE_EQ(z.q[j], seed[j]) << j;
  IKBudget negative_time;
  negative_time.max_iterations = 50;
  negative_time.max_microseconds = -1.0;  // as 0: no time budget (not an exception in the loop)
  const IKResult& t = ik.solve(goal.p, goal.t, seed, negative_time);
  EXPECT_EQ(t.status, IKStatus::kConverged);
  IKBudget huge;
  huge.max_iterations = std::numeric_limits<int>::max();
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
