// Speed of the fitted model: outputs only, and outputs with the Jacobian.
//   taskset -c 0 ./build/bench/benchmarks/bench_model MODEL_FILE
// (make one with `ctrkit fit dupont2010 -o dupont2010.ctrkmodel`).
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/model_file.hpp"

using namespace ctrkit;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: bench_model MODEL_FILE\n");
    return 2;
  }
  const LoadedModel loaded = load_model_file(argv[1]);
  const TipModel& model = loaded.model;
  const Robot& robot = model.robot();
  TipModelEvaluator ev(model);
  const int nj = robot.num_joints(), n = robot.num_tubes();
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int N = 20000;
  std::vector<double> q(static_cast<size_t>(N) * nj);
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < n; ++i) q[k * nj + i] = (2 * U(rng) - 1) * M_PI;
    for (int j = n; j < nj; ++j) {
      const TranslationJoint& t = robot.description().translations[static_cast<size_t>(j - n)];
      q[k * nj + j] = t.lower + (t.upper - t.lower) * U(rng);
    }
  }
  std::printf("%s: angle orders", robot.name().c_str());
  for (int o : model.spec().angle_orders) std::printf(" %d", o);
  std::printf(", %ld stored coefficients per output\n", model.coefficients_per_output());
  double out[6], sink = 0;
  std::vector<double> jac(static_cast<size_t>(6 * nj));
  bench::print("random joints: outputs", bench::time_calls(N, 1, [&](int k) {
                 ev.joints(&q[k * nj], out, nullptr);
                 sink += out[0];
               }));
  bench::print("random joints: outputs + Jacobian", bench::time_calls(N, 1, [&](int k) {
                 ev.joints(&q[k * nj], out, jac.data());
                 sink += jac[1];
               }));
  // A trajectory: consecutive configurations close together (a 1 kHz stream), so the
  // few coefficient blocks in use stay in cache, as in a control loop.
  std::vector<double> traj(static_cast<size_t>(N) * nj);
  for (int k = 0; k < N; ++k)
    for (int j = 0; j < nj; ++j) {
      const double lo = j < n ? -M_PI : robot.description().translations[static_cast<size_t>(j - n)].lower;
      const double hi = j < n ? M_PI : robot.description().translations[static_cast<size_t>(j - n)].upper;
      traj[k * nj + j] = lo + (hi - lo) * (0.5 + 0.45 * std::sin(2 * M_PI * k / N * (1 + 0.3 * j)));
    }
  bench::print("trajectory: outputs", bench::time_calls(N, 1, [&](int k) {
                 ev.joints(&traj[k * nj], out, nullptr);
                 sink += out[0];
               }));
  bench::print("trajectory: outputs + Jacobian", bench::time_calls(N, 1, [&](int k) {
                 ev.joints(&traj[k * nj], out, jac.data());
                 sink += jac[1];
               }));
  std::printf("(checksum %.6f)\n", sink);
  return 0;
}
