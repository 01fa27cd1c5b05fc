// The one LM core of both IKs (src/detail/levenberg_marquardt.hpp), driven by
// a fake problem and a fake clock: the time budget is checked before every
// evaluation (issue 9: it used to be checked once per outer iteration, while one
// iteration may evaluate up to 12 trial points), and the rules for accepting,
// refreshing and stopping hold on a problem whose answer is known in closed form.
#include "detail/levenberg_marquardt.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace ctrkit;

namespace {

// A clock that moves only when told to.
struct FakeClock final : IKClock {
  double t = 0.0;
  double now_us() override { return t; }
};

// A toy "tip": p = (q0, q1, 0.1 + q0 q1 / 10), t = (sin q0 sin q1, cos q0 sin q1, cos q1)
// normalised, with its exact Jacobian. Each evaluation advances the clock by
// `cost_us`; `reject_all` makes every trial point unacceptable (like a stability
// margin that every step would cross), so an iteration tries all its 12 damped steps.
struct ToyProblem {
  FakeClock* clock;
  double cost_us = 100.0;
  bool reject_all = false;
  bool secant = false;
  double lo[2] = {-2.0, -2.0}, hi[2] = {2.0, 2.0};
  double pt[2][6] = {};
  double jpt[2][12] = {};
  bool has[2] = {false, false}, exact[2] = {false, false};
  int evaluations_started_late = 0;  // evaluations begun after the time budget was spent
  double budget_us = 0.0;
  std::vector<double> starts;

  static void tip(const double* q, double* out, double* jac) {
    const double s0 = std::sin(q[0]), c0 = std::cos(q[0]), s1 = std::sin(q[1]), c1 = std::cos(q[1]);
    out[0] = q[0];
    out[1] = q[1];
    out[2] = 0.1 + 0.1 * q[0] * q[1];
    out[3] = s0 * s1;
    out[4] = c0 * s1;
    out[5] = c1;  // a unit vector already
    if (jac == nullptr) return;
    const double j[12] = {1, 0, 0, 1, 0.1 * q[1], 0.1 * q[0], c0 * s1, s0 * c1, -s0 * s1, c0 * c1, 0, -s1};
    for (int k = 0; k < 12; ++k) jac[k] = j[k];
  }
  int num_joints() const { return 2; }
  int num_rotations() const { return 2; }
  const double* lower() const { return lo; }
  const double* upper() const { return hi; }
  void add_rows(SmallQP&, const double*) const {}
  bool evaluate(const double* x, int slot, int) {
    if (clock->t > budget_us) ++evaluations_started_late;
    starts.push_back(clock->t);
    clock->t += cost_us;
    tip(x, pt[slot], secant ? nullptr : jpt[slot]);
    has[slot] = exact[slot] = !secant;
    return true;
  }
  bool acceptable(int) const { return !reject_all; }
  bool differentiate(int slot) {
    double q[2] = {pt[slot][0], pt[slot][1]}, out[6];
    tip(q, out, jpt[slot]);
    has[slot] = exact[slot] = true;
    return true;
  }
  const double* value(int slot) const { return pt[slot]; }
  const double* jacobian(int slot) const { return jpt[slot]; }
  bool has_jacobian(int slot) const { return has[slot]; }
  bool exact_jacobian(int slot) const { return exact[slot]; }
  double secant_update(int from, int to) {
    for (int k = 0; k < 12; ++k) jpt[to][k] = jpt[from][k];  // (a poor update: no change)
    has[to] = true;
    exact[to] = false;
    return 1.0;  // always "mispredicted": refresh
  }
};

struct LMRun {
  IKResult res;
  int cur = 0;
  double x[2];
};

LMRun solve(ToyProblem& p, const double* goal_q, const double* seed, const detail::LMBudget& budget,
          bool secant = false) {
  double goal[6];
  ToyProblem::tip(goal_q, goal, nullptr);
  LMRun run;
  run.x[0] = seed[0];
  run.x[1] = seed[1];
  p.evaluate(run.x, 0, 0);
  run.res.evaluations = 1;
  LMSettings s;
  s.position_tolerance = 1e-9;
  s.angle_tolerance = 1e-9;
  detail::levenberg_marquardt(p, s, budget, Vec3(goal[0], goal[1], goal[2]), Vec3(goal[3], goal[4], goal[5]),
                              0.05, secant, false, run.x, run.res, run.cur);
  return run;
}

}  // namespace

TEST(LevenbergMarquardt, ConvergesToTheKnownAnswer) {
  FakeClock clock;
  ToyProblem p{&clock};
  p.budget_us = 1e300;
  const double goal[2] = {0.4, 0.7}, seed[2] = {0.1, 0.2};
  const LMRun r = solve(p, goal, seed, detail::LMBudget{});
  EXPECT_EQ(r.res.status, IKStatus::kConverged);
  EXPECT_NEAR(r.x[0], 0.4, 1e-8);
  EXPECT_NEAR(r.x[1], 0.7, 1e-8);
  EXPECT_LE(r.res.position_error, 1e-9);
  EXPECT_EQ(r.res.q[0], r.x[0]);
}

TEST(LevenbergMarquardt, TheTimeBudgetIsCheckedBeforeEveryEvaluation) {
  // Every trial point is refused, so each outer iteration would try 12 damped steps.
  // Each evaluation takes 100 us of fake time and the budget is 350 us: the core
  // must stop after the evaluation that crosses it, not at the end of the iteration.
  FakeClock clock;
  ToyProblem p{&clock};
  p.reject_all = true;
  p.budget_us = 350.0;
  detail::LMBudget budget;
  budget.max_microseconds = 350.0;
  budget.clock = &clock;
  budget.start_us = 0.0;
  const double goal[2] = {0.4, 0.7}, seed[2] = {0.1, 0.2};
  const LMRun r = solve(p, goal, seed, budget);
  EXPECT_EQ(p.evaluations_started_late, 0) << "evaluations begun after the budget was spent";
  EXPECT_EQ(r.res.status, IKStatus::kBudget);
  EXPECT_EQ(r.res.evaluations, 4);  // the seed at 0 us, trials at 100, 200, 300 us; none at 400
  EXPECT_EQ(static_cast<int>(p.starts.size()), 4);
  // The answer is the seed (nothing was accepted), evaluated.
  EXPECT_EQ(r.res.iterations, 0);
  EXPECT_EQ(r.x[0], 0.1);
}

TEST(LevenbergMarquardt, TheEvaluationBudgetCountsJacobianPasses) {
  // In secant mode every accepted point's update claims a misprediction, so each
  // step is preceded by an analytic Jacobian pass: both count against the budget.
  FakeClock clock;
  ToyProblem p{&clock};
  p.secant = true;
  p.budget_us = 1e300;
  detail::LMBudget budget;
  budget.max_evaluations = 5;
  const double goal[2] = {0.4, 0.7}, seed[2] = {0.1, 0.2};
  const LMRun r = solve(p, goal, seed, budget, /*secant=*/true);
  EXPECT_LE(r.res.evaluations, 5);
  EXPECT_GE(r.res.jacobians, 1);
  EXPECT_EQ(static_cast<int>(p.starts.size()) + r.res.jacobians, r.res.evaluations);
}

TEST(LevenbergMarquardt, UnreachableTargetsEndAtTheClosestPointWithoutSpendingTheBudget) {
  // p_z = 0.1 + q0 q1 / 10 cannot reach z = 5 inside the box |q| <= 2 (at most 0.5):
  // the error stops decreasing at the box corner and the forecast rule ends the solve.
  FakeClock clock;
  ToyProblem p{&clock};
  p.budget_us = 1e300;
  double goal_pt[6];
  const double q_goal[2] = {1.0, 1.0};
  ToyProblem::tip(q_goal, goal_pt, nullptr);
  LMRun run;
  run.x[0] = 0.5;
  run.x[1] = 0.5;
  p.evaluate(run.x, 0, 0);
  run.res.evaluations = 1;
  LMSettings s;
  detail::LMBudget budget;
  budget.max_evaluations = 1000;
  detail::levenberg_marquardt(p, s, budget, Vec3(1.0, 1.0, 5.0), Vec3(goal_pt[3], goal_pt[4], goal_pt[5]), 0.05,
                              false, false, run.x, run.res, run.cur);
  EXPECT_EQ(run.res.status, IKStatus::kUnreachable);
  EXPECT_LT(run.res.evaluations, 100);
  EXPECT_LE(run.x[0], 2.0);
  EXPECT_LE(run.x[1], 2.0);
}
