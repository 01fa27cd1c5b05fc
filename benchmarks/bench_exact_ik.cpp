// The exact-model IK (issue 12 item 3), one core:
//   taskset -c 1 ./build/tests/benchmarks/bench_exact_ik [cold_count]
// For dupont2010, niti6 and niti4:
//  - per cycle in the loop: ExactCycleIK with the loop's default budget (8 FK
//    evaluations, 300 us) from the previous cycle's solution, along a 20 s master
//    trajectory sampled at 1 kHz (the tips of a smooth joint-space motion through the
//    workspace, every rotation and translation moving: 0.1-0.3 Hz, up to 1.5 rad and
//    the translation ranges); time per call, evaluations, and how many cycles ended
//    within 1e-6 m / 1e-6 rad;
//  - cold targets: random joint vectors inside the limits and coupled limits ->
//    exact tip -> ExactIK::solve_cold from the home (400 evaluations at most);
//    reached when the independent unloaded FK at the answer is within 1e-6 m and
//    1e-6 rad.
// The cycles that did not converge are solved again from the same start with 200
// evaluations: converged there means the budget was short, unreachable a local minimum of the
// task error (a larger budget would not help).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/control/cycle_ik.hpp"
#include "ctrkit/exact_ik.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::control;

namespace {

void run(const char* name, int cold_count) {
  const Robot robot(ctrkit::testing::shipped_robot(name));
  const int n = robot.num_tubes(), nj = robot.num_joints();
  ForwardKinematics fk(robot);
  const std::vector<double> home = ctrkit::testing::home_joints(robot);

  // --- per cycle along a trajectory --------------------------------------------
  const int cycles = 20000;
  std::vector<double> lo(static_cast<size_t>(nj)), hi(static_cast<size_t>(nj));
  for (int j = n; j < nj; ++j) {
    lo[static_cast<size_t>(j)] = robot.description().translations[static_cast<size_t>(j - n)].lower;
    hi[static_cast<size_t>(j)] = robot.description().translations[static_cast<size_t>(j - n)].upper;
  }
  std::vector<std::vector<double>> path(static_cast<size_t>(cycles), std::vector<double>(static_cast<size_t>(nj)));
  for (int k = 0; k < cycles; ++k) {
    const double t = 1e-3 * k;
    std::vector<double>& q = path[static_cast<size_t>(k)];
    for (int i = 0; i < n; ++i) q[static_cast<size_t>(i)] = 1.5 * std::sin(2 * M_PI * (0.1 + 0.05 * i) * t + i);
    for (int j = n; j < nj; ++j) {
      const double mid = 0.5 * (lo[static_cast<size_t>(j)] + hi[static_cast<size_t>(j)]);
      const double amp = 0.45 * (hi[static_cast<size_t>(j)] - lo[static_cast<size_t>(j)]);
      q[static_cast<size_t>(j)] = mid + amp * std::sin(2 * M_PI * (0.13 + 0.04 * j) * t + 0.5 * j);
    }
    robot.project_joints(q.data());
  }
  std::vector<Vec3> pos(static_cast<size_t>(cycles)), tan(static_cast<size_t>(cycles));
  for (int k = 0; k < cycles; ++k) {
    const FKResult& r = fk.solve_warm(path[static_cast<size_t>(k)].data());
    pos[static_cast<size_t>(k)] = r.position();
    tan[static_cast<size_t>(k)] = r.tangent();
  }
  ExactCycleIK cycle(robot);
  std::vector<double> seed = path[0], us;
  us.reserve(static_cast<size_t>(cycles));
  const IKBudget budget;  // the loop's default: 8 evaluations, 300 us
  cycle.solve(pos[0], tan[0], seed.data(), budget);
  long evals = 0, jacs = 0;
  int within = 0, converged = 0, max_evals = 0;
  std::map<std::string, int> unconverged;  // status -> cycles, of those not converged
  // The unconverged cycles' starts (joints and the exact solution's twists there), to solve
  // again below with a large budget.
  struct Miss {
    int cycle;
    std::vector<double> seed, twist;
  };
  std::vector<Miss> missed;
  for (int k = 0; k < cycles; ++k) {
    const double* twist = cycle.ik().current_twist();
    std::vector<double> start_twist = twist != nullptr ? std::vector<double>(twist, twist + n) : std::vector<double>();
    const IKResult& res = cycle.solve(pos[static_cast<size_t>(k)], tan[static_cast<size_t>(k)], seed.data(), budget);
    if (res.status != IKStatus::kConverged && !start_twist.empty()) missed.push_back({k, seed, start_twist});
    us.push_back(res.microseconds);
    evals += res.evaluations;
    jacs += res.jacobians;
    max_evals = std::max(max_evals, res.evaluations);
    converged += res.status == IKStatus::kConverged;
    if (res.status != IKStatus::kConverged) ++unconverged[to_string(res.status)];
    within += res.position_error <= 1e-6 && res.angle_error <= 1e-6;
    if (res.status != IKStatus::kInvalid)
      for (int j = 0; j < nj; ++j) seed[static_cast<size_t>(j)] = res.q[j];
  }
  const bench::Stats s = bench::summarize(us);
  std::printf("%-10s loop cycle (exact IK, 8 evaluations / 300 us): median %7.1f us  p99 %7.1f us  max %7.1f us; "
              "evaluations mean %.2f (Jacobian passes %.2f) max %d; converged %d/%d, within 1e-6 m/rad %d/%d\n",
              name, s.median_us, s.p99_us, *std::max_element(us.begin(), us.end()), double(evals) / cycles,
              double(jacs) / cycles, max_evals, converged, cycles, within, cycles);
  if (!unconverged.empty()) {
    std::printf("%-10s   not converged by status:", name);
    for (const auto& [status, count] : unconverged) std::printf(" %s %d", status.c_str(), count);
    std::printf("\n");
    // Would a larger budget have done it? Each unconverged cycle again, from the same start,
    // with 200 evaluations and no clock; and how many of its starts sat on limits (a box side
    // or a coupled limit within 1 um), which take joints from the task.
    ExactIKSettings big = ExactCycleIK::loop_settings();
    big.max_evaluations = 200;
    ExactIK again(robot, big);
    int fixed = 0, local_minimum = 0;
    std::map<int, int> on_limits;  // limits the start sat on -> cycles
    for (const Miss& m : missed) {
      int active = 0;
      for (int j = n; j < nj; ++j)
        active += m.seed[static_cast<size_t>(j)] - lo[static_cast<size_t>(j)] < 1e-6 ||
                  hi[static_cast<size_t>(j)] - m.seed[static_cast<size_t>(j)] < 1e-6;
      for (const CoupledConstraint& c : robot.coupled_constraints()) active += c.value(m.seed.data()) - c.bound < 1e-6;
      ++on_limits[active];
      if (!again.warm_start(m.seed.data(), m.twist.data())) continue;
      const IKResult& r = again.solve(pos[static_cast<size_t>(m.cycle)], tan[static_cast<size_t>(m.cycle)], m.seed.data());
      fixed += r.status == IKStatus::kConverged;
      local_minimum += r.status == IKStatus::kUnreachable;
    }
    std::printf("%-10s   the same %zu cycles with 200 evaluations: converged %d, local minimum (unreachable) %d; "
                "their starts on limits:", name, missed.size(), fixed, local_minimum);
    for (const auto& [active, count] : on_limits) std::printf(" %d limits %d", active, count);
    std::printf("\n");
  }

  // --- cold targets --------------------------------------------------------------
  if (cold_count <= 0) return;
  ExactIKSettings cs;
  cs.max_evaluations = 400;
  ExactIK ik(robot, cs);
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int reached = 0, tried = 0;
  std::vector<double> cold_us;
  std::vector<int> cold_evals;
  std::vector<double> q(static_cast<size_t>(nj));
  std::vector<std::string> misses;
  while (tried < cold_count) {
    for (int i = 0; i < n; ++i) q[static_cast<size_t>(i)] = (2 * U(rng) - 1) * M_PI;
    for (int j = n; j < nj; ++j)
      q[static_cast<size_t>(j)] = lo[static_cast<size_t>(j)] + (hi[static_cast<size_t>(j)] - lo[static_cast<size_t>(j)]) * U(rng);
    if (!robot.check_joints(q.data(), nj).empty()) continue;  // outside the coupled limits: draw again
    const FKResult& g = fk.solve(q.data());
    if (!g.converged) continue;
    ++tried;
    const Vec3 p = g.position(), t = g.tangent();
    const IKResult& res = ik.solve_cold(p, t, home.data());
    cold_us.push_back(res.microseconds);
    cold_evals.push_back(res.evaluations);
    const FKResult& check = fk.solve(res.q);
    const bool ok = check.converged && (check.position() - p).norm() <= 1e-6 &&
                    ctrkit::testing::angle_between(check.tangent(), t) <= 1e-6 && robot.check_joints(res.q, nj).empty();
    reached += ok;
    if (!ok && misses.size() < 5) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "status %s, error %.3g mm %.3g deg", to_string(res.status),
                    (check.position() - p).norm() * 1e3, ctrkit::testing::angle_between(check.tangent(), t) * 180 / M_PI);
      misses.push_back(buf);
    }
  }
  std::sort(cold_evals.begin(), cold_evals.end());
  const bench::Stats c = bench::summarize(cold_us);
  std::printf("%-10s cold targets: reached %d/%d = %.2f %% (1e-6 m, 1e-6 rad, independent FK); time median %.0f us "
              "p99 %.0f us; evaluations median %d p99 %d\n",
              name, reached, tried, 100.0 * reached / tried, c.median_us, c.p99_us,
              cold_evals[cold_evals.size() / 2], cold_evals[cold_evals.size() * 99 / 100]);
  for (const std::string& m : misses) std::printf("    miss: %s\n", m.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  const int cold = argc > 1 ? std::atoi(argv[1]) : 10000;
  for (const char* name : {"dupont2010", "niti6", "niti4"}) run(name, cold);
}
