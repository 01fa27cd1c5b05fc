#include "ctrkit/tip_ivp.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

// Planar chain of arcs in the x-z plane: (curvature, length) pieces from s = 0.
struct Planar {
  double x = 0, z = 0, phi = 0;  // phi: tangent angle from +z toward +x
  void arc(double kappa, double len) {
    if (kappa == 0.0) {
      x += len * std::sin(phi);
      z += len * std::cos(phi);
    } else {
      x += (std::cos(phi) - std::cos(phi + kappa * len)) / kappa;
      z += (std::sin(phi + kappa * len) - std::sin(phi)) / kappa;
      phi += kappa * len;
    }
  }
};

TipSolution solve(const Robot& r, const double* d, const double* psi,
                  IntegrationSettings s = IntegrationSettings(), unsigned out = kTipShape) {
  TipSolver solver(r, s);
  solver.set_offsets(d);
  TipSolution sol;
  solver.solve(psi, out, sol);
  return sol;
}

}  // namespace

TEST(TipIVP, SingleTubeIsAnArc) {
  const double L = 0.1, R = 0.2;
  Robot r = single_arc(L, R);
  const double d[1] = {0.0};
  for (double psi : {0.0, 1.0, -2.5}) {
    const TipSolution sol = solve(r, d, &psi);
    EXPECT_NEAR(sol.tip.p.x(), R * (1 - std::cos(L / R)), 1e-15);
    EXPECT_NEAR(sol.tip.p.y(), 0.0, 1e-15);
    EXPECT_NEAR(sol.tip.p.z(), R * std::sin(L / R), 1e-15);
    EXPECT_NEAR(sol.tip.R(0, 2), std::sin(L / R), 1e-15);
    EXPECT_NEAR(sol.proximal[0], psi, 1e-15);  // no coupling, no twist
  }
}

TEST(TipIVP, AlignedDupont2010IsAChainOfArcs) {
  Robot r = dupont2010();
  for (double d3 : {-0.018, -0.036, -0.06, -0.075}) {
    const double d[3] = {0.0, 0.0, d3};
    const double psi[3] = {0.0, 0.0, 0.0};
    const TipSolution sol = solve(r, d, psi);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(sol.alpha[i], 0.0, 1e-15);
    // Closed form: u_b = sum k kappa / sum k on each piece between breaks.
    const double k1 = 1.0, k2 = 1.53;
    const double c1 = 1 / 0.242, c2 = 1 / 0.260, c3 = 1 / 0.035;
    const double curved3 = d3 + 0.186, end3 = d3 + 0.243;
    double breaks[] = {0.0, 0.018, 0.150, 0.168, curved3, end3};
    std::sort(std::begin(breaks), std::end(breaks));
    Planar arc;
    for (int k = 0; k + 1 < 6; ++k) {
      const double a = breaks[k], b = breaks[k + 1], m = 0.5 * (a + b);
      if (b - a < 1e-12) continue;
      double num = 0, den = 0;
      if (m < 0.150) { num += k1 * c1; den += k1; }
      if (m < 0.168) { num += m > 0.018 ? k2 * c2 : 0.0; den += k2; }
      if (m < end3) {
        const bool curved = m > curved3;
        num += curved ? 0.07 * c3 : 0.0;
        den += curved ? 0.07 : 0.21;
      }
      arc.arc(num / den, b - a);
    }
    EXPECT_NEAR(sol.tip.p.x(), arc.x, 1e-12) << d3;
    EXPECT_NEAR(sol.tip.p.y(), 0.0, 1e-15);
    EXPECT_NEAR(sol.tip.p.z(), arc.z, 1e-12) << d3;
    EXPECT_NEAR(std::atan2(sol.tip.R(0, 2), sol.tip.R(2, 2)), arc.phi, 1e-12) << d3;
  }
  // MODEL.md: about 126 degrees of total bend at l3 = -18 mm.
  const double d[3] = {0.0, 0.0, -0.018}, psi[3] = {0, 0, 0};
  const TipSolution sol = solve(r, d, psi);
  EXPECT_NEAR(std::acos(sol.tip.R(2, 2)) * 180 / M_PI, 126.0, 0.5);
}

TEST(TipIVP, StraightTubesGiveAStraightLine) {
  RobotDescription desc;
  desc.tubes = {tube({section(0.1, 0.0, 1.0)}), tube({section(0.2, 0.0, 0.3)})};
  Robot r(desc);
  const double d[2] = {0.0, -0.03}, psi[2] = {0.0, 2.0};
  const TipSolution sol = solve(r, d, psi);
  EXPECT_NEAR(sol.tip.p.x(), 0.0, 1e-16);
  EXPECT_NEAR(sol.tip.p.y(), 0.0, 1e-16);
  EXPECT_NEAR(sol.tip.p.z(), 0.17, 1e-15);
  EXPECT_NEAR(sol.alpha[1], 2.0, 1e-15);
}

// Halving the step divides the error by about 2^4 (RK4 + fourth-order Magnus).
namespace {

// Two curved tubes overlapping over 128 mm: one integrated segment.
constexpr double kStudyLength = 0.128;
const double kStudyOffsets[2] = {0.0, 0.0}, kStudyPsi[2] = {0.0, 2.0};
Robot study_robot() { return two_arcs(kStudyLength, 0.1, 1.0, kStudyLength, 0.08, 1.2); }
IntegrationSettings study_steps(int order, int steps) {
  IntegrationSettings s;
  s.order = order;
  s.max_turn = 2.0;
  s.max_step = kStudyLength / steps;
  return s;
}

// On the study robot, the step halved from 4 to `last_steps` steps against
// `ref_steps` steps of the same order: the tip and the input angle fall by a ratio in
// [lo, hi] per halving, and with `sensitivity` the input angle's sensitivity by at
// least lo (at order 4 it is not yet asymptotic at 4 steps: 11.8 there, then 13-15).
void convergence_study(int order, int ref_steps, int last_steps, double lo, double hi, bool sensitivity) {
  const Robot r = study_robot();
  const TipSolution exact =
      solve(r, kStudyOffsets, kStudyPsi, study_steps(order, ref_steps), kTipShape | kTipSensitivity);
  double prev_p = 0, prev_a = 0, prev_s = 0;
  std::printf("  order %d\n  steps   tip error (m)   ratio   alpha error (rad)   ratio   d alpha/d psi error   ratio\n",
              order);
  for (int steps = 4; steps <= last_steps; steps *= 2) {
    const TipSolution sol =
        solve(r, kStudyOffsets, kStudyPsi, study_steps(order, steps), kTipShape | kTipSensitivity);
    const double ep = (sol.tip.p - exact.tip.p).norm();
    const double ea = std::fabs(sol.alpha[1] - exact.alpha[1]);
    const double es = std::fabs(sol.dproximal[1][1] - exact.dproximal[1][1]);
    std::printf("  %5d   %.3e       %5.1f   %.3e           %5.1f   %.3e             %5.1f\n", steps, ep,
                prev_p > 0 ? prev_p / ep : 0.0, ea, prev_a > 0 ? prev_a / ea : 0.0, es,
                prev_s > 0 ? prev_s / es : 0.0);
    if (prev_p > 0) {
      EXPECT_GT(prev_p / ep, lo) << steps;
      EXPECT_LT(prev_p / ep, hi) << steps;
      EXPECT_GT(prev_a / ea, lo) << steps;
      EXPECT_LT(prev_a / ea, hi) << steps;
      if (sensitivity) EXPECT_GT(prev_s / es, lo) << steps;
    }
    prev_p = ep;
    prev_a = ea;
    prev_s = es;
  }
}

}  // namespace

// RK4 and the fourth-order Magnus step: the error falls by 16 per halving.
TEST(TipIVP, ConvergesAtFourthOrder) { convergence_study(4, 2048, 64, 12.0, 20.0, false); }

// Order 6 (Butcher's RK6 and the Gauss-node Magnus step): by 64 per halving, for
// the angles and for the backbone; the sensitivities, integrated by the same
// stages, converge with them. Both orders converge to the same solution.
TEST(TipIVP, ConvergesAtSixthOrder) {
  convergence_study(6, 1024, 32, 45.0, 90.0, true);
  const Robot r = study_robot();
  const TipSolution exact = solve(r, kStudyOffsets, kStudyPsi, study_steps(6, 1024));
  const TipSolution exact4 = solve(r, kStudyOffsets, kStudyPsi, study_steps(4, 2048));
  EXPECT_LT((exact4.tip.p - exact.tip.p).norm(), 1e-12);
  EXPECT_LT(std::fabs(exact4.alpha[1] - exact.alpha[1]), 1e-11);
}

// IntegrationSettings::for_tolerance meets the error it is asked for on the shipped
// robots and on niti6 with long curved sections (always overlapping: the worst case
// its constants were measured on), against order 6 at steps 32 times finer.
TEST(TipIVP, ToleranceIsMetOnTheShippedRobots) {
  RobotDescription long_curves = shipped_robot("niti6");
  const double curved[3] = {0.120, 0.110, 0.100};
  for (int i = 0; i < 3; ++i) long_curves.tubes[static_cast<size_t>(i)].sections.back().length = curved[i];
  long_curves.name = "niti6-long";
  const std::vector<Robot> robots = {dupont2010(), niti4(), Robot(shipped_robot("niti6")), Robot(long_curves)};
  IntegrationSettings ref;
  ref.order = 6;
  ref.max_step /= 32;
  ref.max_turn /= 32;
  for (const Robot& r : robots) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> U(-M_PI, M_PI);
    TipSolver exact(r, ref), loose(r, IntegrationSettings::for_tolerance(1e-6)),
        tight(r, IntegrationSettings::for_tolerance(1e-9));
    double worst_loose = 0.0, worst_tight = 0.0;
    TubePlacement place;
    for (int k = 0; k < 40; ++k) {
      const std::vector<double> q = random_feasible_joints(r, rng);
      r.place(q.data(), place);
      double psi[kMaxTubes];
      for (int i = 0; i < r.num_tubes(); ++i) psi[i] = U(rng);
      TipSolution a, b, c;
      exact.set_offsets(place.offset);
      loose.set_offsets(place.offset);
      tight.set_offsets(place.offset);
      exact.solve(psi, kTipShape, a);
      loose.solve(psi, kTipShape, b);
      tight.solve(psi, kTipShape, c);
      worst_loose = std::max(worst_loose, (b.tip.p - a.tip.p).norm());
      worst_tight = std::max(worst_tight, (c.tip.p - a.tip.p).norm());
    }
    std::printf("  %s: worst tip error %.2e m asking 1e-6, %.2e m asking 1e-9\n", r.name().c_str(), worst_loose,
                worst_tight);
    EXPECT_LE(worst_loose, 1e-6) << r.name();
    EXPECT_LE(worst_tight, 1e-9) << r.name();
  }
}

TEST(TipIVP, SensitivitiesMatchFiniteDifferences) {
  for (int order : {4, 6}) {
    SCOPED_TRACE(order);
    Robot r = dupont2010();
    const double d[3] = {0.0, 0.0, -0.07};
    const double psi[3] = {0.0, 1.1, -2.3};
    IntegrationSettings settings;
    settings.order = order;
    TipSolver solver(r, settings);
    solver.set_offsets(d);
    TipSolution sol;
    solver.solve(psi, kTipSensitivity, sol);
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      double pp[3] = {psi[0], psi[1], psi[2]}, pm[3] = {psi[0], psi[1], psi[2]};
      pp[k] += h;
      pm[k] -= h;
      TipSolution a, b;
      solver.solve(pp, kTipTorsionOnly, a);
      solver.solve(pm, kTipTorsionOnly, b);
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(sol.dproximal[i][k], (a.proximal[i] - b.proximal[i]) / (2 * h), 1e-8)
            << i << "," << k;
    }
  }
}

TEST(TipIVP, OnlyAngleDifferencesMatter) {
  Robot r = dupont2010();
  const double d[3] = {0.0, 0.0, -0.05};
  const double a[3] = {0.0, 0.7, 1.9}, b[3] = {5.0, 5.7, 6.9};
  const TipSolution sa = solve(r, d, a), sb = solve(r, d, b);
  EXPECT_NEAR(sa.alpha[1], sb.alpha[1], 1e-12);
  EXPECT_NEAR(sa.alpha[2], sb.alpha[2], 1e-12);
  EXPECT_LT((sa.tip.p - sb.tip.p).norm(), 1e-14);
  EXPECT_NEAR(sb.proximal[0] - sa.proximal[0], 5.0, 1e-12);
}
