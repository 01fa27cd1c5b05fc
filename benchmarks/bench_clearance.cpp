// Cost of the anatomy's distances and of the backbone's clearance with its joint
// gradient (docs/performance.md, "Clearance"). Meshes built in code: the straight
// lumen of tests/cpp/test_meshes.hpp and a bent one (a quarter torus of a tube,
// the shape tools/make_phantom.py makes), and a chamber with two posts.
//
//   taskset -c 1 ./build/tests/benchmarks/bench_clearance [configurations]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/clearance.hpp"
#include "ctrkit/exact_ik.hpp"
#include "test_meshes.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {


std::vector<std::vector<double>> feasible_joints(const Robot& r, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<std::vector<double>> out;
  while (static_cast<int>(out.size()) < count) out.push_back(random_feasible_joints(r, rng));
  return out;
}

void run(const std::string& robot_name, const std::string& scene, std::shared_ptr<Anatomy> anatomy, int count) {
  const Robot r(shipped_robot(robot_name));
  const auto qs = feasible_joints(r, count, 7);
  ForwardKinematics fk(r);
  LoadedForwardKinematics lfk(r);
  BackboneClearance grid(r, anatomy);
  ClearanceSettings es;
  es.exact = true;
  BackboneClearance exact(r, anatomy, es);
  std::vector<int> ok;
  for (int k = 0; k < count; ++k)
    if (fk.solve(qs[static_cast<size_t>(k)].data()).converged) ok.push_back(k);
  std::printf("%s in %s: %zu of %d configurations converged\n", robot_name.c_str(), scene.c_str(), ok.size(), count);
  double sink = 0.0;
  auto at = [&](int k) { return qs[static_cast<size_t>(ok[static_cast<size_t>(k) % ok.size()])].data(); };
  const int m = static_cast<int>(ok.size());
  int minima = 0, samples = 0;
  std::vector<double> t_grid, t_exact, t_all, t_grad;
  for (int k = 0; k < m; ++k) {
    const double* q = at(k);
    const FKResult& res = fk.solve(q);
    auto t0 = std::chrono::steady_clock::now();
    const ClearanceResult& g = grid.evaluate(fk, q, 5e-3);
    auto t1 = std::chrono::steady_clock::now();
    t_grid.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    minima += g.num_minima;
    samples += g.samples;
    // The gradient: the derivative pass with a break at each minimum.
    const Mat3 bishop = res.tip.R * rot_z(-(fk.psi()[fk.tip_solver().segments().tip_tube()] + res.rotation));
    double psi[kMaxTubes];
    for (int i = 0; i < r.num_tubes(); ++i) psi[i] = fk.psi()[i] + res.rotation;
    lfk.adopt_unloaded(q, psi, bishop, res.tip);
    double gr[kMaxClearanceMinima * kMaxJoints];
    LoadedDerivatives tip;
    t0 = std::chrono::steady_clock::now();
    grid.gradients(lfk, gr, &tip);
    t1 = std::chrono::steady_clock::now();
    t_grad.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    sink += gr[0];
    t0 = std::chrono::steady_clock::now();
    sink += exact.evaluate(fk, q, 5e-3).closest.clearance;
    t1 = std::chrono::steady_clock::now();
    t_exact.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    t0 = std::chrono::steady_clock::now();
    sink += exact.evaluate(fk, q, INFINITY).closest.clearance;
    t1 = std::chrono::steady_clock::now();
    t_all.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  bench::print("  clearance, grid (threshold 5 mm)", bench::summarize(t_grid));
  std::printf("    mean samples %.1f, minima below 5 mm %.2f\n", double(samples) / m, double(minima) / m);
  bench::print("  joint gradient of the minima + tip Jacobian", bench::summarize(t_grad));
  bench::print("  clearance, exact (threshold 5 mm)", bench::summarize(t_exact));
  bench::print("  clearance, exact, resolved everywhere", bench::summarize(t_all));
  std::printf("  (checksum %.3g)\n", sink);
}

}  // namespace

int main(int argc, char** argv) {
  const int count = argc > 1 ? std::atoi(argv[1]) : 2000;
  {
    auto a = std::make_shared<Anatomy>();
    a->add(lumen_mesh(0.03, -0.01, 0.3, 96, 60).build(AnatomySide::kInside, "wide lumen"));
    AnatomyFieldSettings s;
    s.threads = 1;
    a->build_field(s);
    const AnatomyFieldInfo& i = a->field_info();
    std::printf("grid of a straight lumen (r 30 mm, 290 mm, %ld triangles): %.2f s, %ld of %ld bricks fine, %.1f MB\n",
                a->num_triangles(), i.seconds, i.fine_bricks, i.bricks, i.bytes / 1e6);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-0.03, 0.03), z(0.0, 0.29);
    std::vector<Vec3> pts;
    for (int k = 0; k < 100000; ++k) pts.emplace_back(u(rng), u(rng), z(rng));
    double sink = 0.0;
    size_t next = 0;
    bench::print("field(x) with gradient (per point)", bench::time_calls(1000, 100, [&](int) {
      Vec3 g;
      sink += a->field(pts[next++ % pts.size()], &g) + g.x();
    }));
    bench::print("exact(x) (per point)", bench::time_calls(1000, 10, [&](int k) {
      sink += a->exact(pts[static_cast<size_t>(k % pts.size())]).distance;
    }));
    std::printf("(checksum %.3g)\n", sink);
    run("dupont2010", "the straight lumen", a, count);
    run("niti6", "the straight lumen", a, count);
  }
  return 0;
}
