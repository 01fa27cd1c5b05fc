// The cold start of the forward kinematics (no previous solution), per robot:
// the default, which searches for the stable branch only where the robot could be
// bistable (TipSolver::has_unique_solution false at the joints' translations), against
// one plain Newton solve from untwisted tubes (cold_search off, the solver alone).
// Prints the share of random joint vectors (inside the limits and coupled limits)
// whose translations are certified convex, each way's median / mean time and
// tip passes, and how often the two disagree on the tip (the plain solve on
// another branch or not converged).
//
//   build/bench/bench_cold_fk [count]     (taskset -c 1 for the timings)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/robot_file.hpp"
#include "ctrkit/stability.hpp"

using namespace ctrkit;


int main(int argc, char** argv) {
  const int count = argc > 1 ? std::atoi(argv[1]) : 2000;
  const std::string robots = CTRKIT_ROBOTS_DIR, tests = CTRKIT_TEST_ROBOTS_DIR;
  const std::string files[] = {robots + "/dupont2010.yaml", robots + "/niti4.yaml", robots + "/niti6.yaml",
                               robots + "/twotube.yaml", tests + "/../../examples/my_robot/lab3.yaml",
                               tests + "/snap2.yaml", tests + "/snap3.yaml"};
  std::printf("%d random joint vectors per robot; times per solve\n", count);
  std::printf("%-11s %9s  %-22s %-22s %6s %10s\n", "robot", "certified", "default cold (median/mean)",
              "plain Newton", "ratio", "differ");
  for (const std::string& file : files) {
    const Robot r(load_robot_file(file).description);
    std::mt19937 rng(3);
    std::vector<std::vector<double>> qs;
    for (int k = 0; k < count; ++k) qs.push_back(bench::random_joints(r, rng));
    FKSettings plain_settings;
    plain_settings.cold_search = false;
    ForwardKinematics fk(r), plain(r, plain_settings);
    // Certified share: the measure at each sample's translations.
    int certified = 0, differ = 0;
    double passes = 0, plain_passes = 0;
    for (int k = 0; k < count; ++k) {
      const FKResult& a = fk.solve(qs[static_cast<size_t>(k)].data());
      passes += a.passes;
      if (fk.tip_solver().has_unique_solution()) ++certified;
      const Vec3 p = a.tip.p;
      const bool ok = a.converged;
      const FKResult& b = plain.solve(qs[static_cast<size_t>(k)].data());
      plain_passes += b.passes;
      if (ok != b.converged || (ok && (b.tip.p - p).norm() > 1e-9)) ++differ;
    }
    double sink = 0;
    // Every sample at new translations, as a cold start in a batch sees them.
    const bench::Stats cold = bench::time_calls(count, 1, [&](int k) {
      sink += fk.solve(qs[static_cast<size_t>(k)].data()).tip.p[0];
    });
    const bench::Stats newton = bench::time_calls(count, 1, [&](int k) {
      sink += plain.solve(qs[static_cast<size_t>(k)].data()).tip.p[0];
    });
    // The certificate alone: what the default adds to a cold start at new translations.
    TipSolver tips(r);
    std::vector<std::vector<double>> offsets;
    for (int k = 0; k < count; ++k) {
      TubePlacement place;
      r.place(qs[static_cast<size_t>(k)].data(), place);
      offsets.emplace_back(place.offset, place.offset + r.num_tubes());
    }
    const bench::Stats certificate = bench::time_calls(count, 1, [&](int k) {
      tips.set_offsets(offsets[static_cast<size_t>(k)].data());
      sink += tips.has_unique_solution();
    });
    const bench::Stats rebuild = bench::time_calls(count, 1, [&](int k) {
      tips.set_offsets(offsets[static_cast<size_t>(k)].data());
      sink += tips.segments().segments().size();
    });
    char a[64], b[64];
    std::snprintf(a, sizeof a, "%7.2f / %7.2f us", cold.median_us, cold.mean_us);
    std::snprintf(b, sizeof b, "%7.2f / %7.2f us", newton.median_us, newton.mean_us);
    std::printf("%-11s %8.1f%%  %-22s %-22s %6.2f %9.1f%%   passes %.1f vs %.1f%s\n", r.name().c_str(),
                100.0 * certified / count, a, b, cold.mean_us / newton.mean_us, 100.0 * differ / count,
                passes / count, plain_passes / count, std::isfinite(sink) ? "" : " ");
    std::printf("%-11s certificate %.2f us (median; segment rebuild alone %.2f us), %zu segments\n", "",
                certificate.median_us, rebuild.median_us, tips.segments().segments().size());
  }
  return 0;
}
