// Elastic stability (docs/stability.md): 10 000 random solves of every built-in
// robot, of the two snapping test robots (tests/robots/snap2.yaml, snap3.yaml) and
// of a new user's snapping design (examples/my_robot/lab3.yaml),
// cold (with the branch search) and warm from the previous random sample (a far
// start, which lands on other branches). Every converged solution's stability is
// checked independently by the loaded solver's Jacobi test at zero load (its own
// integration, with the backbone orientation): "unstable reported as success"
// counts the solutions whose status is stable or bistable but whose independent
// measure is <= 0, and must be 0. Then the cost of the measure.
//
//   build/bench/bench_stability [count]     (taskset -c 1 for the timings)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/loaded_kinematics.hpp"
#include "ctrkit/robot_file.hpp"
#include "ctrkit/stability.hpp"

using namespace ctrkit;

namespace {

struct Counts {
  int solves = 0, converged = 0, stable = 0, bistable = 0, unstable = 0, not_converged = 0;
  int success_but_unstable = 0;  // must be 0
  int unstable_but_stable = 0;   // reported unstable, independent measure > 0
};

void check(const Robot& r, const FKResult& res, const double* q, LoadedForwardKinematics& loaded,
           Counts& c) {
  ++c.solves;
  switch (res.status) {
    case FKStatus::kStable: ++c.stable; break;
    case FKStatus::kBistable: ++c.bistable; break;
    case FKStatus::kUnstable: ++c.unstable; break;
    case FKStatus::kNotConverged: ++c.not_converged; break;
  }
  if (!res.converged) return;
  ++c.converged;
  LoadedFKResult start;
  start.converged = true;
  for (int i = 0; i < r.num_tubes(); ++i) start.twist[i] = res.twist[i];
  start.theta1 = q[0];
  const LoadedFKResult& lr = loaded.solve(q, TipWrench(), &start);
  if (!lr.converged) return;
  LoadedDerivatives d;
  loaded.derivatives(kStability, d);
  const bool success = res.status == FKStatus::kStable || res.status == FKStatus::kBistable;
  if (success && !(d.stability > 0.0)) ++c.success_but_unstable;
  if (res.status == FKStatus::kUnstable && d.stability > 0.0) ++c.unstable_but_stable;
}

void print(const char* what, const Counts& c) {
  std::printf("  %-5s %6d solves: stable %6d  bistable %5d  unstable %5d  not converged %3d  | "
              "unstable reported as success %d, reported unstable but stable %d\n",
              what, c.solves, c.stable, c.bistable, c.unstable, c.not_converged,
              c.success_but_unstable, c.unstable_but_stable);
}

}  // namespace

int main(int argc, char** argv) {
  const int count = argc > 1 ? std::atoi(argv[1]) : 10000;
  const std::string robots = CTRKIT_ROBOTS_DIR, tests = CTRKIT_TEST_ROBOTS_DIR;
  // Every built-in robot, the two snapping test robots and a new user's snapping design.
  const std::vector<std::string> files = {robots + "/dupont2010.yaml", robots + "/niti4.yaml",
                                          robots + "/twotube.yaml", tests + "/snap2.yaml",
                                          tests + "/snap3.yaml", robots + "/niti6.yaml",
                                          tests + "/../../examples/my_robot/lab3.yaml"};
  int total_bad = 0;
  for (const std::string& file : files) {
    const Robot r(load_robot_file(file).description);
    ForwardKinematics fk(r), warm(r);
    LoadedForwardKinematics loaded(r);
    std::mt19937 rng(2026);
    Counts cold_counts, warm_counts;
    std::vector<double> prev_twist(static_cast<size_t>(r.num_tubes()), 0.0);
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < count; ++k) {
      const std::vector<double> q = bench::random_joints(r, rng);
      const FKResult& c = fk.solve(q.data());
      check(r, c, q.data(), loaded, cold_counts);
      const FKResult& w = warm.solve(q.data(), prev_twist.data());
      check(r, w, q.data(), loaded, warm_counts);
      for (int i = 0; i < r.num_tubes(); ++i) prev_twist[static_cast<size_t>(i)] = c.twist[i];
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("%s (%d random joint vectors, %.1f s)\n", r.name().c_str(), count, secs);
    print("cold", cold_counts);
    print("warm", warm_counts);
    total_bad += cold_counts.success_but_unstable + warm_counts.success_but_unstable;
  }
  std::printf("unstable solutions reported as success, all robots: %d\n\n", total_bad);

  // Cost: FK with the measure (the final pass carries the Jacobi fields), the
  // measure alone on a tip pass, and the cold search.
  for (const std::string& file : {files[0], files[1], files[3]}) {
    const Robot r(load_robot_file(file).description);
    std::mt19937 rng(7);
    std::vector<std::vector<double>> qs;
    for (int k = 0; k < 2000; ++k) qs.push_back(bench::random_joints(r, rng));
    ForwardKinematics fk(r);
    FKSettings single;
    single.cold_search = false;
    ForwardKinematics fk_single(r, single);
    std::printf("%s\n", r.name().c_str());
    bench::print("  FK cold with the branch search",
                 bench::time_calls(2000, 1, [&](int k) { fk.solve(qs[static_cast<size_t>(k)].data()); }));
    bench::print("  FK cold, one Newton solve (cold_search off)",
                 bench::time_calls(2000, 1, [&](int k) { fk_single.solve(qs[static_cast<size_t>(k)].data()); }));
    // Warm: a configuration 1 mrad / 0.01 mm away from the last.
    std::vector<double> q = qs[0];
    fk.solve(q.data());
    bench::print("  FK warm (1 mrad steps), measure included", bench::time_calls(20000, 1, [&](int k) {
                   q[1] += (k % 2 ? -1e-3 : 1e-3);
                   fk.solve_warm(q.data());
                 }));
    TipSolver tips(r);
    TubePlacement place;
    r.place(qs[0].data(), place);
    tips.set_offsets(place.offset);
    TipSolution sol;
    double psi[kMaxTubes] = {};
    bench::print("  tip pass, shape only", bench::time_calls(20000, 1, [&](int k) {
                   psi[1] = 1e-4 * k;
                   tips.solve(psi, kTipShape, sol);
                 }));
    bench::print("  tip pass, shape + stability measure", bench::time_calls(20000, 1, [&](int k) {
                   psi[1] = 1e-4 * k;
                   tips.solve(psi, kTipShape | kTipStability, sol);
                 }));
    bench::print("  stability_measure(tips, psi) alone", bench::time_calls(20000, 1, [&](int k) {
                   psi[1] = 1e-4 * k;
                   stability_measure(tips, psi, sol);
                 }));
  }
  return total_bad == 0 ? 0 : 1;
}
