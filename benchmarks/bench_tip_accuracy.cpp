// The tip initial-value pass at a requested accuracy, order 4 against order 6, one core:
//   taskset -c 0 ./build/bench/benchmarks/bench_tip_accuracy [configurations]
// For each robot (dupont2010, niti6, niti6 with 120/110/100 mm curved sections so
// that the curved parts always overlap, niti4) and each tolerance (1e-6, 1e-9 m):
// the coarsest step scale (max_step = 25 mm x scale, max_turn = 0.1 rad x scale,
// scales 2^(-k/2)) whose worst tip position error over random feasible joint
// vectors is within the tolerance, for each order, and the median time of one pass
// (angles and tip frame) there; then IntegrationSettings::for_tolerance, which
// picks the order and steps of each segment from the tolerance without a search. The reference: order 6 at scale 1/64; its
// distance from order 4 at scale 1/64 is printed as a check.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "ctrkit/tip_ivp.hpp"
#include "test_robots.hpp"

using namespace ctrkit;

namespace {

struct Case {
  std::vector<double> offset, psi;
};

IntegrationSettings scaled(double scale, int order) {
  IntegrationSettings s;
  s.max_step = 0.025 * scale;
  s.max_turn = std::min(2.0, 0.1 * scale);
  s.order = order;
  return s;
}

// Tip positions of every case at the given settings.
std::vector<Vec3> tips(const Robot& robot, const std::vector<Case>& cases, const IntegrationSettings& s) {
  TipSolver solver(robot, s);
  std::vector<Vec3> out;
  TipSolution sol;
  for (const Case& c : cases) {
    solver.set_offsets(c.offset.data());
    solver.solve(c.psi.data(), kTipShape, sol);
    out.push_back(sol.tip.p);
  }
  return out;
}

double worst(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double w = 0.0;
  for (size_t k = 0; k < a.size(); ++k) w = std::max(w, (a[k] - b[k]).norm());
  return w;
}

void run(const std::string& name, const Robot& robot, int count) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-M_PI, M_PI);
  std::vector<Case> cases(static_cast<size_t>(count));
  TubePlacement place;
  for (Case& c : cases) {
    const std::vector<double> q = ctrkit::testing::random_feasible_joints(robot, rng);
    robot.place(q.data(), place);
    c.offset.assign(place.offset, place.offset + robot.num_tubes());
    c.psi.resize(static_cast<size_t>(robot.num_tubes()));
    for (double& p : c.psi) p = U(rng);
  }
  const std::vector<Vec3> ref = tips(robot, cases, scaled(1.0 / 64, 6));
  std::printf("%s: %d configurations; reference order 6 at scale 1/64, order 4 there differs by %.2e m\n",
              name.c_str(), count, worst(ref, tips(robot, cases, scaled(1.0 / 64, 4))));
  // Steps per pass, worst error and the median time of one pass at settings s.
  auto measure = [&](const IntegrationSettings& s, double& steps, double& err, double& median) {
    err = worst(ref, tips(robot, cases, s));
    TipSolver solver(robot, s);
    long total = 0;
    TipSolution sol;
    double sink = 0.0;
    // Offsets set outside the timed pass: the segment table depends only on the
    // translations, and a study sweeps the rotations at fixed translations.
    const int reps = std::max(1, 20000 / count);
    std::vector<double> us;
    for (const Case& c : cases) {
      solver.set_offsets(c.offset.data());
      total += solver.segments().total_steps();
      const bench::Stats one = bench::time_calls(reps, 1, [&](int) {
        solver.solve(c.psi.data(), kTipShape, sol);
        sink += sol.tip.p.x();
      });
      us.push_back(one.median_us);
    }
    std::sort(us.begin(), us.end());
    steps = double(total) / count;
    median = us[us.size() / 2] + (sink == 12345.0 ? 1e-9 : 0.0);
  };
  for (double tol : {1e-6, 1e-9}) {
    for (int order : {4, 6}) {
      double scale = 0.0;
      for (int k = -8; k <= 12 && scale == 0.0; ++k) {  // scales 16 .. 1/64
        const double s = std::pow(2.0, -0.5 * k);
        if (worst(ref, tips(robot, cases, scaled(s, order))) <= tol) scale = s;
      }
      if (scale == 0.0) {
        std::printf("  tolerance %.0e m, order %d: not met at scale 1/64\n", tol, order);
        continue;
      }
      double steps, err, median;
      measure(scaled(scale, order), steps, err, median);
      std::printf("  tolerance %.0e m, order %d, coarsest scale %6.3f (max_step %6.2f mm, max_turn %.3f rad): "
                  "steps/pass %5.1f, worst error %.2e m, median %6.3f us\n",
                  tol, order, scale, 25.0 * scale, std::min(2.0, 0.1 * scale), steps, err, median);
    }
    double steps, err, median;
    measure(IntegrationSettings::for_tolerance(tol), steps, err, median);
    std::printf("  tolerance %.0e m, IntegrationSettings::for_tolerance: steps/pass %5.1f, worst error %.2e m, "
                "median %6.3f us\n", tol, steps, err, median);
  }
}

Robot long_overlap_niti6() {
  RobotDescription d = ctrkit::testing::shipped_robot("niti6");
  const double curved[3] = {0.120, 0.110, 0.100};
  for (int i = 0; i < 3; ++i) d.tubes[static_cast<size_t>(i)].sections.back().length = curved[i];
  d.name = "niti6-long";
  return Robot(d);
}

}  // namespace

int main(int argc, char** argv) {
  const int count = argc > 1 ? std::max(10, std::atoi(argv[1])) : 200;
  run("dupont2010", ctrkit::testing::dupont2010(), count);
  run("niti6", Robot(ctrkit::testing::shipped_robot("niti6")), count);
  run("niti6, curved sections 120/110/100 mm", long_overlap_niti6(), count);
  run("niti4", ctrkit::testing::niti4(), count);
}
