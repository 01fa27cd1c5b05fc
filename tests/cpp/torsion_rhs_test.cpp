#include "ctrkit/torsion_rhs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "ctrkit/fast_math.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

// The three-tube overlap of dupont2010 at d3 = -75 mm, s in [111, 150] mm.
Segment three_curved_segment() {
  static Robot r = dupont2010();
  SegmentTable t(r);
  const double d[3] = {0.0, 0.0, -0.075};
  t.build(d, IntegrationSettings());
  for (const Segment& s : t.segments())
    if (s.count == 3 && s.steps > 0 && s.s0 > 0.11) return s;
  ADD_FAILURE() << "no three-tube curved segment";
  return {};
}

}  // namespace

// The right-hand side equals MODEL.md written out directly:
// u_i,xy = Rz(-theta_i) u_b, dm_i = k_xy,i (u_ix u^_iy - u_iy u^_ix), u^_i = (0, kappa_i).
TEST(Model, RhsMatchesTheEquationsAsWritten) {
  const Segment seg = three_curved_segment();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-4.0, 4.0);
  for (int trial = 0; trial < 50; ++trial) {
    TorsionState y, dy;
    for (int c = 0; c < seg.count; ++c) {
      y.theta[c] = U(rng);
      y.moment[c] = 0.1 * U(rng);
    }
    double ub[2];
    torsion_rhs<false>(seg, y, dy, ub);
    // Reference from Table 1 (tube 1, tube 2 curved, tube 3 curved) and MODEL.md.
    const double kxy[3] = {1.0, 1.53, 0.07}, kappa[3] = {1 / 0.242, 1 / 0.260, 1 / 0.035};
    const double K = kxy[0] + kxy[1] + kxy[2];
    Eigen::Vector2d u_b(0, 0);
    for (int c = 0; c < 3; ++c)
      u_b += kxy[c] * Eigen::Rotation2Dd(y.theta[c]).toRotationMatrix() *
             Eigen::Vector2d(0.0, kappa[c]) / K;
    EXPECT_NEAR(ub[0], u_b.x(), 1e-13);
    EXPECT_NEAR(ub[1], u_b.y(), 1e-13);
    double total = 0.0;
    for (int c = 0; c < seg.count; ++c) {
      const Eigen::Vector2d u_i = Eigen::Rotation2Dd(-y.theta[c]).toRotationMatrix() * u_b;
      const double uhat_x = 0.0, uhat_y = kappa[c];
      EXPECT_NEAR(dy.moment[c], kxy[c] * (u_i.x() * uhat_y - u_i.y() * uhat_x), 1e-12);
      EXPECT_NEAR(dy.theta[c], y.moment[c] / (kxy[c] / 1.3), 1e-12);
      total += dy.moment[c];
    }
    // Internal torques cancel: the sum of the moments is conserved.
    EXPECT_NEAR(total, 0.0, 1e-12);
  }
}

TEST(Model, SensitivityIsTheJacobianOfTheRhs) {
  const Segment seg = three_curved_segment();
  const int n = seg.count;
  TorsionState y, dy;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-3.0, 3.0);
  for (int c = 0; c < n; ++c) {
    y.theta[c] = U(rng);
    y.moment[c] = 0.05 * U(rng);
  }
  // Columns = unit perturbations of each theta: dsens.moment[:, k] = d(dm)/d(theta_k).
  TorsionSensitivity sens{}, dsens{};
  for (int k = 0; k < n; ++k) sens.theta[k][k] = 1.0;
  double ub[2];
  torsion_rhs<true>(seg, y, dy, ub, n, &sens, &dsens);
  const double h = 1e-6;
  for (int k = 0; k < n; ++k) {
    TorsionState yp = y, ym = y, dp, dm;
    yp.theta[k] += h;
    ym.theta[k] -= h;
    torsion_rhs<false>(seg, yp, dp, ub);
    torsion_rhs<false>(seg, ym, dm, ub);
    for (int c = 0; c < n; ++c) {
      const double fd = (dp.moment[c] - dm.moment[c]) / (2 * h);
      EXPECT_NEAR(dsens.moment[c][k], fd, 1e-7 * (1.0 + std::fabs(fd)));
      EXPECT_NEAR(dsens.theta[c][k], 0.0, 1e-15);
    }
  }
}

TEST(FastMath, SincosMatchesLibm) {
  std::mt19937_64 rng(11);
  for (double range : {1.0, 10.0, 1e3, 9e4}) {
    std::uniform_real_distribution<double> U(-range, range);
    double worst = 0.0;
    for (int i = 0; i < 200000; ++i) {
      const double x = U(rng);
      double s, c;
      fast_sincos(x, s, c);
      worst = std::max({worst, std::fabs(s - std::sin(x)), std::fabs(c - std::cos(x))});
    }
    EXPECT_LE(worst, 4.5e-16) << "range " << range;
  }
  // Quadrant boundaries and the library fallback.
  for (double x : {0.0, M_PI / 4, M_PI / 2, M_PI, -M_PI / 2, 1e6, -3e7}) {
    double s, c;
    fast_sincos(x, s, c);
    EXPECT_NEAR(s, std::sin(x), 4.5e-16) << x;
    EXPECT_NEAR(c, std::cos(x), 4.5e-16) << x;
  }
}
