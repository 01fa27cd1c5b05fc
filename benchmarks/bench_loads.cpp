// Speed of the exact model under a tip wrench (docs/loads.md), one core:
//   taskset -c 1 ./build/bench/benchmarks/bench_loads
// niti4 (absolute stiffness) with random joints and random tip wrenches (force
// components in [-0.2, 0.2] N, moment components in [-2, 2] mN m). Prints
// per-call medians: the unloaded FK for comparison, the loaded FK cold (from the
// unloaded solution, then the load) and warm (previous solution of a nearby
// configuration and load: a 1 kHz step), and the derivatives after a solve
// (compliance; compliance + joint Jacobian + stability), and the simulated
// plant's contact plane solved per loop cycle (control/tip_load.hpp). Another
// shipped robot by name as the first argument. Then niti6 at 0.05 N along x, the
// case compared with other libraries (docs/performance.md), with the passes a warm
// solve takes and the integration steps a pass.
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/control/tip_load.hpp"
#include "ctrkit/loaded_kinematics.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::control;

// niti6 with 0.05 N along x, the case of the side-by-side comparison with other
// libraries (docs/performance.md): random feasible joints; warm from the solution at
// a configuration 1 mrad and 10 um away, each joint in a random direction (the
// relative angles change by up to 2 mrad). Passes a solve and integration steps a pass.
void niti6_at_the_peers_load() {
  const Robot robot(ctrkit::testing::shipped_robot("niti6"));
  const int nj = robot.num_joints(), N = 2000;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> sign(0, 1);
  std::vector<std::vector<double>> q, near;
  for (int k = 0; k < N; ++k) {
    q.push_back(ctrkit::testing::random_feasible_joints(robot, rng));
    std::vector<double> p = q.back();
    for (int j = 0; j < nj; ++j)
      p[static_cast<size_t>(j)] += (sign(rng) ? 1.0 : -1.0) * (j < robot.num_tubes() ? 1e-3 : 1e-5);
    robot.project_joints(p.data());
    near.push_back(p);
  }
  TipWrench w;
  w.force = Vec3(0.05, 0.0, 0.0);
  LoadedForwardKinematics fk(robot);
  std::vector<LoadedFKResult> start;
  for (int k = 0; k < N; ++k) start.push_back(fk.solve(near[static_cast<size_t>(k)].data(), w));
  double sink = 0, passes = 0, steps = 0;
  int failed = 0;
  std::printf("niti6, 0.05 N along x, %d random feasible configurations\n", N);
  bench::print("loaded FK cold", bench::time_calls(N, 1, [&](int k) {
                 const LoadedFKResult& r = fk.solve(q[static_cast<size_t>(k)].data(), w);
                 failed += r.converged ? 0 : 1;
                 sink += r.tip.p.x();
               }));
  bench::print("loaded FK warm (from 1 mrad, 10 um away)", bench::time_calls(N, 1, [&](int k) {
                 const LoadedFKResult& r = fk.solve(q[static_cast<size_t>(k)].data(), w, &start[static_cast<size_t>(k)]);
                 failed += r.converged ? 0 : 1;
                 passes += r.passes;
                 steps += r.steps;
                 sink += r.tip.p.x();
               }));
  std::printf("    warm: %.2f passes a solve, %.1f integration steps a pass; not converged %d (checksum %.6g)\n",
              passes / N, steps / passes, failed, sink);
}

int main(int argc, char** argv) {
  // A shipped robot by name (default niti4).
  Robot robot = argc > 1 ? Robot(ctrkit::testing::shipped_robot(argv[1])) : ctrkit::testing::niti4();
  const int nj = robot.num_joints();
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int N = 5000;
  std::vector<std::vector<double>> q(N, std::vector<double>(static_cast<size_t>(nj)));
  std::vector<TipWrench> load(N);
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < robot.num_tubes(); ++i) q[k][i] = (2 * U(rng) - 1) * M_PI;
    for (size_t j = 0; j < robot.description().translations.size(); ++j) {
      const TranslationJoint& t = robot.description().translations[j];
      q[k][robot.num_tubes() + j] = t.lower + (t.upper - t.lower) * U(rng);
    }
    load[k].force = 0.2 * Vec3(2 * U(rng) - 1, 2 * U(rng) - 1, 2 * U(rng) - 1);
    load[k].moment = 2e-3 * Vec3(2 * U(rng) - 1, 2 * U(rng) - 1, 2 * U(rng) - 1);
  }
  std::printf("%s, default settings, %d random configurations and tip wrenches\n", robot.name().c_str(), N);
  double sink = 0;
  ForwardKinematics unloaded(robot);
  bench::print("unloaded FK cold", bench::time_calls(N, 1, [&](int k) {
                 sink += unloaded.solve(q[k].data()).tip.p.x();
               }));
  LoadedForwardKinematics fk(robot);
  bench::print("loaded FK, zero load, cold", bench::time_calls(N, 1, [&](int k) {
                 sink += fk.solve(q[k].data(), TipWrench{}).tip.p.x();
               }));
  double iters = 0, levels = 0;
  int failed = 0;
  bench::print("loaded FK cold", bench::time_calls(N, 1, [&](int k) {
                 const LoadedFKResult& r = fk.solve(q[k].data(), load[k]);
                 iters += r.iterations;
                 levels += r.load_levels;
                 failed += r.converged ? 0 : 1;
                 sink += r.tip.p.x();
               }));
  std::printf("    mean Newton iterations %.2f (unloaded start included), load levels %.2f, "
              "not converged %d\n", iters / N, levels / N, failed);
  // Warm: a 1 kHz step of a brisk motion (1 mrad per rotation, 10 um per
  // translation) and of the load (0.1 %), from the solution before it.
  iters = 0;
  std::vector<double> samples;
  samples.reserve(N);
  for (int k = 0; k < N; ++k) {
    fk.solve(q[k].data(), load[k]);
    std::vector<double> p = q[k];
    for (int j = 0; j < nj; ++j) p[static_cast<size_t>(j)] += j < robot.num_tubes() ? 1e-3 : 1e-5;
    TipWrench w = load[k];
    w.force *= 1.001;
    w.moment *= 1.001;
    const auto t0 = std::chrono::steady_clock::now();
    const LoadedFKResult& r = fk.solve_warm(p.data(), w);
    const auto t1 = std::chrono::steady_clock::now();
    iters += r.iterations;
    sink += r.tip.p.x();
    samples.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  bench::print("loaded FK warm", bench::summarize(samples));
  std::printf("    mean Newton iterations warm %.2f\n", iters / N);
  LoadedDerivatives d;
  for (unsigned what : {unsigned(kCompliance), unsigned(kCompliance | kJointJacobian | kStability)}) {
    samples.clear();
    for (int k = 0; k < N; ++k) {
      fk.solve(q[k].data(), load[k]);
      const auto t0 = std::chrono::steady_clock::now();
      fk.derivatives(what, d);
      const auto t1 = std::chrono::steady_clock::now();
      sink += d.compliance[0];
      samples.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    bench::print(what == kCompliance ? "compliance (after a solve)"
                                     : "compliance + joint Jacobian + stability",
                 bench::summarize(samples));
  }
  // The simulated plant's contact plane in the loop (control/tip_load.hpp): a
  // 1 kHz step of a brisk motion, warm from the previous step, for a plane across
  // the tangent with the unloaded tip 2 mm inside, 1000 N/m (in contact every call).
  {
    ForwardKinematics free(robot);
    samples.clear();
    double solves = 0, contact = 0;
    int not_converged = 0;
    const int M = N / 5;
    for (int k = 0; k < M; ++k) {
      const FKResult& f0 = free.solve(q[k].data());
      TipLoadSettings s;
      s.contact = true;
      s.plane_normal = (-f0.tangent() + Vec3(0.3, 0.2, 0.0)).normalized();
      s.plane_point = f0.position() + 2e-3 * s.plane_normal;
      s.stiffness = 1000.0;
      TipLoadModel model(robot, s);
      if (!model.solve(q[k].data(), false).converged) {
        ++not_converged;
        continue;
      }
      std::vector<double> p = q[k];
      for (int j = 0; j < nj; ++j) p[static_cast<size_t>(j)] += j < robot.num_tubes() ? 1e-3 : 1e-5;
      const auto t0 = std::chrono::steady_clock::now();
      const TipLoadModel::Result& r = model.solve(p.data(), true);
      const auto t1 = std::chrono::steady_clock::now();
      not_converged += r.converged ? 0 : 1;
      solves += r.solves;
      contact += r.contact_force;
      samples.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    bench::print("contact plane, warm (1 kHz step)", bench::summarize(samples));
    std::printf("    %d configurations: mean loaded solves per call %.2f, mean contact force %.3f N, "
                "not converged %d\n", M, solves / M, contact / M, not_converged);
  }
  std::printf("(checksum %.3g)\n", sink);
  niti6_at_the_peers_load();
}
