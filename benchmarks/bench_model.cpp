// Speed of the fitted model: outputs only, and outputs with the Jacobian.
//   taskset -c 0 ./build/bench/benchmarks/bench_model MODEL_FILE
// (make one with `ctrkit fit dupont2010 -o dupont2010.ctrkmodel`).
#include <cmath>
#include <cstdio>
#include <cstdlib>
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
  // Random joints within the limits and the coupled limits (by rejection), inside the
  // model's domain: the configurations a controller commands.
  auto draw = [&](double* x) {
    for (int tries = 0; tries < 100000; ++tries) {
      for (int i = 0; i < n; ++i) x[i] = (2 * U(rng) - 1) * M_PI;
      for (int j = n; j < nj; ++j) {
        const TranslationJoint& t = robot.description().translations[static_cast<size_t>(j - n)];
        x[j] = t.lower + (t.upper - t.lower) * U(rng);
      }
      bool ok = model.in_domain(x);
      for (const CoupledConstraint& c : robot.coupled_constraints()) ok = ok && c.value(x) >= c.bound - 1e-12;
      if (ok) return;
    }
    std::fprintf(stderr, "bench_model: no random joints inside the model's domain\n");
    std::exit(2);
  };
  std::vector<double> q(static_cast<size_t>(N) * nj);
  for (int k = 0; k < N; ++k) draw(&q[static_cast<size_t>(k) * nj]);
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
  // Without coupled limits: a sinusoid in each joint over its range. With them (or a
  // model's domain that is no box in the joints): straight segments between random
  // joints 1000 calls apart (the limits, the coupled limits and the domain are convex,
  // so every point stays inside).
  std::vector<double> traj(static_cast<size_t>(N) * nj), a(static_cast<size_t>(nj)), b(static_cast<size_t>(nj));
  if (robot.coupled_constraints().empty() && !model.mapped()) {
    for (int k = 0; k < N; ++k)
      for (int j = 0; j < nj; ++j) {
        const double lo = j < n ? -M_PI : robot.description().translations[static_cast<size_t>(j - n)].lower;
        const double hi = j < n ? M_PI : robot.description().translations[static_cast<size_t>(j - n)].upper;
        traj[k * nj + j] = lo + (hi - lo) * (0.5 + 0.45 * std::sin(2 * M_PI * k / N * (1 + 0.3 * j)));
      }
  } else {
    draw(b.data());
    for (int k = 0; k < N; ++k) {
      const int step = k % 1000;
      if (step == 0) {
        a = b;
        draw(b.data());
      }
      const double w = step / 1000.0;
      for (int j = 0; j < nj; ++j) traj[static_cast<size_t>(k) * nj + j] = (1 - w) * a[j] + w * b[j];
    }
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
