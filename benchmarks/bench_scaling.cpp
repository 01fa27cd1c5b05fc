// How the exact model's cost grows with the number of sections and of tubes, one core.
//   taskset -c 0 ./build/bench/benchmarks/bench_scaling
// Sections: dupont2010 with every section cut into k equal pieces (the same robot:
// the tip moves only by the integrator's error, printed), at random joints. Tubes:
// n = 2..8 nested tubes, each straight with a curved end (stiffness falling 0.6x a
// tube), the tip pass and the cold FK without the branch search (one Newton solve).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

Robot cut_sections(const RobotDescription& base, int pieces) {
  RobotDescription d = base;
  for (Tube& t : d.tubes) {
    std::vector<Section> cut;
    for (const Section& s : t.sections)
      for (int k = 0; k < pieces; ++k) {
        Section p = s;
        p.length = s.length / pieces;
        cut.push_back(p);
      }
    t.sections = cut;
  }
  return Robot(d);
}

Robot nested_tubes(int n) {
  RobotDescription d;
  for (int i = 0; i < n; ++i) {
    const double ei = std::pow(0.6, i);
    d.tubes.push_back(tube({section(0.10 + 0.03 * i, 0.0, ei), section(0.06, 0.10 + 0.05 * i, ei)}));
    if (i > 0) d.translations.push_back(translation({i}, true, -0.03 * i - 0.03, -0.03 * i + 0.02));
  }
  return Robot(d);
}

struct Cost {
  double segments = 0, steps = 0, rebuild_us = 0, tip_us = 0;
  Vec3 mean_tip = Vec3::Zero();
};

// Tip passes at random joints (the table rebuilt for each, as a batch does).
Cost tip_cost(const Robot& r, int count) {
  std::mt19937 rng(1);
  const int n = r.num_tubes(), nf = r.num_free_translations();
  std::vector<std::vector<double>> psi, tr;
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < count; ++k) {
    std::vector<double> p(static_cast<size_t>(n), 0.0), t(static_cast<size_t>(nf));
    for (int i = 1; i < n; ++i) p[static_cast<size_t>(i)] = M_PI * (2 * U(rng) - 1);
    for (int j = 0; j < nf; ++j) {
      const TranslationJoint& tj = r.description().translations[static_cast<size_t>(r.free_translations()[j])];
      t[static_cast<size_t>(j)] = tj.lower + (tj.upper - tj.lower) * U(rng);
    }
    psi.push_back(p);
    tr.push_back(t);
  }
  Cost c;
  TipSolver solver(r);
  TipSolution sol;
  for (int k = 0; k < count; ++k) {
    solver.set_free_translations(tr[static_cast<size_t>(k)].data());
    c.segments += static_cast<double>(solver.segments().segments().size()) / count;
    c.steps += static_cast<double>(solver.segments().total_steps()) / count;
  }
  SegmentTable table(r);
  c.rebuild_us = bench::time_calls(count, 1, [&](int k) {
                   double offset[kMaxTubes];
                   r.reduced_offsets(tr[static_cast<size_t>(k)].data(), offset);
                   table.build(offset, IntegrationSettings());
                 }).median_us;
  c.tip_us = bench::time_calls(count, 1, [&](int k) {
               solver.set_free_translations(tr[static_cast<size_t>(k)].data());
               solver.solve(psi[static_cast<size_t>(k)].data(), kTipShape, sol);
               c.mean_tip += sol.tip.p / count;
             }).median_us;
  return c;
}

}  // namespace

int main() {
  const RobotDescription dupont = dupont2010_description();
  std::printf("sections: dupont2010, every section cut in k pieces, 5000 random joints\n");
  std::printf("%4s %9s %9s %8s %11s %9s %14s %12s\n", "k", "sections", "segments", "steps", "rebuild us",
              "tip us", "tip us/segment", "tip moved m");
  Vec3 reference = Vec3::Zero();
  for (int k : {1, 2, 4, 8, 16, 32, 64}) {
    const Robot r = cut_sections(dupont, k);
    double sections = 0;
    for (int i = 0; i < r.num_tubes(); ++i) sections += static_cast<double>(r.tube(i).sections.size()) / r.num_tubes();
    const Cost c = tip_cost(r, 5000);
    if (k == 1) reference = c.mean_tip;
    std::printf("%4d %9.1f %9.1f %8.1f %11.3f %9.3f %14.4f %12.1e\n", k, sections, c.segments, c.steps, c.rebuild_us,
                c.tip_us, c.tip_us / c.segments, (c.mean_tip - reference).norm());
  }

  std::printf("\ntubes: n nested tubes (straight, curved end), 5000 random joints\n");
  std::printf("%4s %9s %8s %11s %9s %14s %12s\n", "n", "segments", "steps", "rebuild us", "tip us", "FK cold us",
              "Newton its");
  for (int n = 2; n <= 8; ++n) {
    const Robot r = nested_tubes(n);
    const Cost c = tip_cost(r, 5000);
    FKSettings settings;
    settings.cold_search = false;
    ForwardKinematics fk(r, settings);
    std::mt19937 rng(2);
    std::vector<std::vector<double>> q;
    for (int k = 0; k < 2000; ++k) q.push_back(bench::random_joints(r, rng));
    double iterations = 0;
    const bench::Stats cold = bench::time_calls(2000, 1, [&](int k) {
      iterations += fk.solve(q[static_cast<size_t>(k)].data()).iterations / 2000.0;
    });
    std::printf("%4d %9.1f %8.1f %11.3f %9.3f %14.3f %12.2f\n", n, c.segments, c.steps, c.rebuild_us, c.tip_us,
                cold.median_us, iterations);
  }
  return 0;
}
