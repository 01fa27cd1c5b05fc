// Cost and accuracy of the anatomy's distances and of the backbone's clearance
// with its joint gradient (docs/performance.md, "Clearance"). Meshes built in code
// (tests/cpp/test_meshes.hpp): a lumen around each robot's own bent backbone (the
// shape tools/make_phantom.py makes), a wide straight lumen, a chamber with posts.
//
//   taskset -c 1 ./build/bench/benchmarks/bench_clearance cost [N]       # the loop's cost
//   ./build/bench/benchmarks/bench_clearance accuracy [N]                # against brute force
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/clearance.hpp"
#include "test_meshes.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

double us_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

// Joints whose backbone a 4 mm lumen follows: each robot bent, tubes turned against
// each other (niti6 as in the tests; dupont2010 alike).
std::vector<double> lumen_joints(const std::string& robot) {
  if (robot == "niti6") return {0.0, 2.0, -1.0, -0.16, -0.2, -0.25};
  return {0.0, 2.0, -1.0, 0.025, -0.0465};
}

void print_field_info(const char* what, const Anatomy& a) {
  const AnatomyFieldInfo& i = a.field_info();
  std::printf("%s: %ld triangles; grid %.2f s, %ld of %ld bricks fine, %.1f MB\n", what, a.num_triangles(), i.seconds,
              i.fine_bricks, i.bricks, i.bytes / 1e6);
}

// The loop's case: joints near the lumen's (inside it, mostly 0.5-3 mm from the
// wall), the threshold the exact IK uses (clearance 0.3 mm + activation 2 mm).
void cost(const std::string& name, int count) {
  const Robot r(shipped_robot(name));
  const std::vector<double> q0 = lumen_joints(name);
  auto a = std::make_shared<Anatomy>();
  a->add(robot_lumen(r, q0.data(), 0.004));
  AnatomyFieldSettings fs;
  fs.threads = 1;
  a->build_field(fs);
  print_field_info((name + ": a 4 mm lumen around its backbone").c_str(), *a);
  ForwardKinematics fk(r);
  LoadedForwardKinematics lfk(r);
  std::mt19937 rng(5);
  std::normal_distribution<double> rot(0.0, 0.05), trans(0.0, 0.001);
  std::vector<std::vector<double>> qs;
  while (static_cast<int>(qs.size()) < count) {
    std::vector<double> q = q0;
    for (int j = 0; j < r.num_joints(); ++j) q[static_cast<size_t>(j)] += j < r.num_tubes() ? rot(rng) : trans(rng);
    r.project_joints(q.data());
    if (fk.solve(q.data()).converged) qs.push_back(q);
  }
  const double threshold = 3e-4 + 2e-3;
  for (const double spacing : {1e-3, 2e-3}) {
    ClearanceSettings cs;
    cs.sample_spacing = spacing;
    BackboneClearance grid(r, a, cs);
    std::vector<double> t_eval, t_grad, t_jac;
    long samples = 0, minima = 0, below = 0;
    double sink = 0.0;
    for (const std::vector<double>& q : qs) {
      const FKResult& res = fk.solve(q.data());
      auto t0 = std::chrono::steady_clock::now();
      const ClearanceResult& g = grid.evaluate(fk, q.data(), threshold);
      t_eval.push_back(us_since(t0));
      samples += g.samples;
      minima += g.num_minima;
      below += g.closest.clearance < 3e-4;
      const Mat3 bishop = res.tip.R * rot_z(-(fk.psi()[fk.tip_solver().segments().tip_tube()] + res.rotation));
      double psi[kMaxTubes];
      for (int i = 0; i < r.num_tubes(); ++i) psi[i] = fk.psi()[i] + res.rotation;
      lfk.adopt_unloaded(q.data(), psi, bishop, res.tip);
      LoadedDerivatives tip;
      t0 = std::chrono::steady_clock::now();
      lfk.derivatives(kJointJacobian, tip);  // what the IK pays without the anatomy
      t_jac.push_back(us_since(t0));
      double gr[kMaxClearanceMinima * kMaxJoints];
      t0 = std::chrono::steady_clock::now();
      grid.gradients(lfk, gr, &tip);  // the same pass, with the minima's gradients
      t_grad.push_back(us_since(t0));
      sink += gr[0] + tip.joint_jacobian[0];
    }
    const int m = static_cast<int>(qs.size());
    std::printf("  sample spacing %.0f mm: mean %.1f distance samples, %.2f minima below %.1f mm, "
                "%.1f %% of the joints below the 0.3 mm margin\n",
                spacing * 1e3, double(samples) / m, double(minima) / m, threshold * 1e3, 100.0 * below / m);
    bench::print("    clearance (grid)", bench::summarize(t_eval));
    bench::print("    tip Jacobian pass alone (the IK's)", bench::summarize(t_jac));
    bench::print("    the same pass with the minima's gradients", bench::summarize(t_grad));
    std::printf("    (checksum %.3g)\n", sink);
  }
}

// Largest differences against a brute force: the exact backbone every 0.25 mm, every
// triangle of every mesh (AnatomyMesh::closest_brute_force), the outermost tube's radius.
void accuracy(const std::string& mesh_name, std::shared_ptr<Anatomy> a, int count) {
  for (const std::string name : {"niti6", "dupont2010"}) {
    const Robot r(shipped_robot(name));
    ForwardKinematics fk(r);
    ClearanceSettings es;
    es.exact = true;
    ClearanceSettings coarse;
    coarse.sample_spacing = 2e-3;
    BackboneClearance exact(r, a, es), grid(r, a), grid2(r, a, coarse);
    std::mt19937 rng(11);
    double worst_exact = 0.0, worst_exact_clear = 0.0, worst_grid = 0.0, worst_grid2 = 0.0, lowest = INFINITY,
           highest = -INFINITY;
    int n = 0, near = 0, clear = 0;
    const auto t0 = std::chrono::steady_clock::now();
    while (n < count) {
      const std::vector<double> q = random_feasible_joints(r, rng);
      if (!fk.solve(q.data()).converged) continue;
      ++n;
      const double ref = brute_force_clearance(r, *a, fk, q.data(), 2.5e-4);
      const double e = exact.evaluate(fk, q.data(), INFINITY).closest.clearance;
      const double g = grid.evaluate(fk, q.data(), INFINITY).closest.clearance;
      const double g2 = grid2.evaluate(fk, q.data(), INFINITY).closest.clearance;
      worst_exact = std::max(worst_exact, std::fabs(e - ref));
      if (ref >= 0.0) {
        worst_exact_clear = std::max(worst_exact_clear, std::fabs(e - ref));
        ++clear;
      }
      // The grid where it is fine: from h (0.5 mm) through the wall to the band
      // (3 mm) less the widest tube's radius (1.4 mm) off it.
      if (ref >= -5e-4 && ref <= 3e-3 - 1.4e-3) {
        worst_grid = std::max(worst_grid, std::fabs(g - ref));
        worst_grid2 = std::max(worst_grid2, std::fabs(g2 - ref));
        ++near;
      }
      lowest = std::min(lowest, ref);
      highest = std::max(highest, ref);
    }
    std::printf("  %s, %s: %d joint vectors (clearance %.1f .. %.1f mm), %.0f s\n", name.c_str(), mesh_name.c_str(),
                n, lowest * 1e3, highest * 1e3, us_since(t0) * 1e-6);
    std::printf("    largest |exact - brute force| %.3g mm (%.3g mm for the %d clear ones); |grid - brute force| "
                "%.3g mm for the %d from -0.5 to 1.6 mm (%.3g mm sampled every 2 mm)\n",
                worst_exact * 1e3, worst_exact_clear * 1e3, clear, worst_grid * 1e3, near, worst_grid2 * 1e3);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "cost";
  const int count = argc > 2 ? std::atoi(argv[2]) : (mode == "cost" ? 2000 : 1000);
  if (mode != "cost" && mode != "accuracy" && mode != "all") {
    std::fprintf(stderr, "usage: bench_clearance [cost|accuracy|all] [N]\n");
    return 2;
  }
  if (mode != "accuracy") {
    auto a = std::make_shared<Anatomy>();
    a->add(lumen_mesh(0.03, -0.01, 0.3, 96, 60).build(AnatomySide::kInside, "wide lumen"));
    AnatomyFieldSettings s;
    s.threads = 1;
    a->build_field(s);
    print_field_info("a straight lumen (r 30 mm, 310 mm)", *a);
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
    cost("niti6", count);
    cost("dupont2010", count);
  }
  if (mode != "cost") {
    AnatomyFieldSettings s;
    s.threads = 2;
    auto lumen = std::make_shared<Anatomy>();
    lumen->add(lumen_mesh(0.03, -0.02, 0.3, 48, 32).build(AnatomySide::kInside, "wide lumen"));
    lumen->build_field(s);
    print_field_info("a straight lumen (r 30 mm, 320 mm, 48 facets)", *lumen);
    accuracy("the straight lumen", lumen, count);
    auto posts = std::make_shared<Anatomy>();
    const double lo[3] = {-0.08, -0.08, -0.02}, hi[3] = {0.08, 0.08, 0.27};
    posts->add(box_mesh(lo, hi).build(AnatomySide::kInside, "chamber"));
    const double c1[3] = {0.03, 0.0, 0.17}, c2[3] = {-0.02, 0.025, 0.12}, c3[3] = {0.0, -0.03, 0.2};
    posts->add(sphere_mesh(0.012, c1, 3).build(AnatomySide::kOutside, "post 1"));
    posts->add(sphere_mesh(0.008, c2, 3).build(AnatomySide::kOutside, "post 2"));
    posts->add(sphere_mesh(0.010, c3, 3).build(AnatomySide::kOutside, "post 3"));
    posts->build_field(s);
    print_field_info("a chamber (160 x 160 x 290 mm) with three spherical posts", *posts);
    accuracy("the chamber with posts", posts, count);
  }
  return 0;
}
