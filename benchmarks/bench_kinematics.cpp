// Speed of the exact model on dupont2010 with the default settings, one core.
//   taskset -c 0 ./build/bench/benchmarks/bench_kinematics
// Prints per-call medians: tip IVP (one pass with the tip frame), forward
// kinematics from the joints cold (zero twist, one Newton solve: cold_search off) and warm (previous solution of a
// nearby configuration), with both Jacobian methods.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/batch.hpp"
#include "ctrkit/tip_grid.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using ctrkit::testing::dupont2010;


int main() {
  Robot robot = dupont2010();
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int N = 20000;
  std::vector<std::array<double, 5>> q(N);
  for (auto& v : q) v = {(2 * U(rng) - 1) * M_PI, (2 * U(rng) - 1) * M_PI, (2 * U(rng) - 1) * M_PI,
                         0.05 * U(rng), -0.075 + 0.057 * U(rng)};

  std::printf("dupont2010, default settings (max_step %.3f m, max_turn %.2f rad), %d configurations\n",
              IntegrationSettings().max_step, IntegrationSettings().max_turn, N);
  TipSolver tips(robot);
  TipSolution sol;
  double sink = 0;
  int steps = 0;
  for (int k = 0; k < 1000; ++k) {
    tips.set_free_translations(&q[k][4]);
    steps += tips.segments().total_steps();
  }
  std::printf("mean integration steps per pass: %.1f\n", steps / 1000.0);
  auto tip_ivp = [&](int k) {
    tips.set_free_translations(&q[k][4]);
    const double psi[3] = {0.0, q[k][1], q[k][2]};
    tips.solve(psi, kTipShape, sol);
    sink += sol.tip.p.x();
  };
  bench::print("tip IVP (angles + tip frame)", bench::time_calls(N, 1, tip_ivp));
  SegmentTable table(robot);
  auto rebuild = [&](int k) {
    double offset[3];
    robot.reduced_offsets(&q[k][4], offset);
    table.build(offset, IntegrationSettings());
    sink += table.segments().size();
  };
  bench::print("  of which: segment table rebuild", bench::time_calls(N, 1, rebuild));

  // The same passes as one batch on one thread (SIMD lanes), the rows as above and
  // as a fit's slice (all rows at one translation); best of 5.
  {
    std::vector<double> psi(2 * N), tr(N), alpha(2 * N), tip(6 * N), det(N), qrows(5 * N), measure(N), where(N);
    for (int k = 0; k < N; ++k) {
      psi[2 * k] = q[k][1];
      psi[2 * k + 1] = q[k][2];
      tr[k] = q[k][4];
    }
    auto best_of_5 = [&](const char* name, auto&& call) {
      double best = 1e300;
      for (int rep = 0; rep < 5; ++rep) {
        const auto t0 = std::chrono::steady_clock::now();
        call();
        best = std::min(best, std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
      }
      sink += tip[0] + det[0] + measure[0];
      std::printf("%-44s %8.3f us/config   %6.0f k configs/s\n", name, best / N, N / best * 1e3);
    };
    auto grid = [&](double* d) {
      solve_tip_grid(robot, IntegrationSettings(), psi.data(), tr.data(), N, 1, {alpha.data(), tip.data(), d});
    };
    best_of_5("tip IVP batch, random rows (1 thread)", [&] { grid(nullptr); });
    for (int k = 0; k < N; ++k) tr[k] = -0.05;
    best_of_5("tip IVP batch, one translation (1 thread)", [&] { grid(nullptr); });
    // A fit's slice: with the determinant of the angle map (the variations).
    best_of_5("tip IVP + det batch, one translation", [&] { grid(det.data()); });
    const double l3 = -0.05;
    tips.set_free_translations(&l3);
    bench::print("tip IVP + variations, one at a time", bench::time_calls(N, 1, [&](int k) {
                   const double p[3] = {0.0, psi[2 * k], psi[2 * k + 1]};
                   tips.solve(p, kTipShape | kTipSensitivity, sol);
                   sink += sol.dproximal[1][1];
                 }));
    // A stability map's translation node: the Jacobi measure of every row.
    for (int k = 0; k < N; ++k) {
      for (int j = 0; j < 5; ++j) qrows[5 * k + j] = q[k][j];
      qrows[5 * k + 3] = 0.02;
      qrows[5 * k + 4] = -0.05;
    }
    best_of_5("stability measure batch, one translation", [&] {
      stability_rows(robot, IntegrationSettings(), qrows.data(), psi.data(), N, 1,
                     {alpha.data(), measure.data(), where.data()});
    });
    TubePlacement place;
    robot.place(qrows.data(), place);
    tips.set_offsets(place.offset);
    bench::print("stability measure, one at a time", bench::time_calls(N, 1, [&](int k) {
                   const double p[3] = {0.0, psi[2 * k], psi[2 * k + 1]};
                   tips.solve(p, kTipStability, sol);
                   sink += sol.stability;
                 }));
  }

  for (JacobianMethod method : {JacobianMethod::kVariational, JacobianMethod::kFiniteDifference}) {
    FKSettings settings;
    settings.jacobian = method;
    // One Newton solve from untwisted tubes: the solver itself. The default cold
    // start adds the branch search (bench_stability, docs/stability.md).
    settings.cold_search = false;
    ForwardKinematics fk(robot, settings);
    const char* m = method == JacobianMethod::kVariational ? "variational" : "finite-diff";
    double iters = 0;
    auto cold = [&](int k) {
      const FKResult& r = fk.solve(q[k].data());
      iters += r.iterations;
      sink += r.tip.p.x();
    };
    char name[96];
    std::snprintf(name, sizeof name, "FK cold, %s Jacobian", m);
    bench::print(name, bench::time_calls(N, 1, cold));
    std::printf("    mean Newton iterations cold: %.2f\n", iters / N);
    // Warm: each configuration is a small move (a 1 kHz step of a brisk motion:
    // 1 mrad per rotation, 10 um per translation) from the one solved before.
    iters = 0;
    auto warm = [&](int k) {
      std::array<double, 5> p = q[k];
      fk.solve(p.data());
      for (int j = 0; j < 3; ++j) p[j] += 1e-3;
      p[3] += 1e-5;
      p[4] += 1e-5;
      const auto t0 = std::chrono::steady_clock::now();
      const FKResult& r = fk.solve_warm(p.data());
      const auto t1 = std::chrono::steady_clock::now();
      iters += r.iterations;
      sink += r.tip.p.x();
      return std::chrono::duration<double, std::micro>(t1 - t0).count();
    };
    std::vector<double> samples;
    for (int k = 0; k < N; ++k) samples.push_back(warm(k));
    std::snprintf(name, sizeof name, "FK warm, %s Jacobian", m);
    bench::print(name, bench::summarize(samples));
    std::printf("    mean Newton iterations warm: %.2f\n", iters / N);
  }
  std::printf("(checksum %.6f)\n", sink);
  return 0;
}
