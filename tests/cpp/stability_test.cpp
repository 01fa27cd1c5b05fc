// The elastic stability measure (stability.hpp) and the cold start's branch search:
// closed forms of the Jacobi equation for two curved tubes, agreement with the
// loaded solver's measure at zero load, and a quasi-static rotation through a snap.
#include "ctrkit/stability.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "ctrkit/loaded_kinematics.hpp"
#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

constexpr double kNu = 0.3;

// Two tubes curved along their whole common length L (both from s = 0 to the
// tip), radius r each: the overlap parameter is lambda = L sqrt((1 + nu) / r^2).
Robot equal_arcs(double lambda, double length = 0.1) {
  const double r = length * std::sqrt(1.0 + kNu) / lambda;
  return two_arcs(length, r, 1.0, length, r, 0.6);
}

// Tube 2 reaches beta behind s = 0 through a straight transmission (twisting
// only there); q = (theta1, theta2, l2) with l2 = -beta the offset of tube 2.
Robot arcs_with_transmission(double lambda, double beta, double length = 0.1) {
  const double r = length * std::sqrt(1.0 + kNu) / lambda;
  RobotDescription d;
  d.tubes = {tube({section(length, r, 1.0)}), tube({section(beta, 0.0, 0.6), section(length, r, 0.6)})};
  d.translations = {translation({1}, true, -beta, -beta)};
  return Robot(d);
}

FKSettings no_search() {
  FKSettings s;
  s.cold_search = false;
  return s;
}

// Ten times finer steps than the default: the fourth-order discretisation error
// of the Jacobi fields drops from ~1e-6 to ~1e-10, below the closed forms' bounds.
FKSettings fine() {
  FKSettings s = no_search();
  s.integration.max_turn = 0.01;
  return s;
}

}  // namespace

// Anti-aligned tubes (alpha = pi) are an equilibrium with no twist. Its Jacobi
// equation is eta'' = -(lambda / L)^2 eta with eta(L) = 1, eta'(L) = 0, so
// det X(s) = cos(lambda (L - s) / L) and the measure is cos(lambda) (lambda < pi):
// the bifurcation at lambda = pi / 2 (Dupont et al. 2010, Gilbert et al. 2016).
TEST(Stability, AntiAlignedArcsMatchTheClosedForm) {
  for (double lambda : {0.3, 0.93, 1.2, 1.5, 1.55, 1.59, 1.65, 2.0, 2.8}) {
    Robot r = equal_arcs(lambda);
    ForwardKinematics fk(r, fine()), coarse(r, no_search());
    const double q[2] = {0.0, M_PI};
    const FKResult& res = fk.solve(q);
    ASSERT_TRUE(res.converged);
    EXPECT_NEAR(res.twist[1] - res.twist[0], 0.0, 1e-12);
    EXPECT_NEAR(res.stability, std::cos(lambda), 2e-8) << "lambda " << lambda;
    // At the default steps the error is the discretisation's, ~1e-6.
    EXPECT_NEAR(coarse.solve(q).stability, std::cos(lambda), 5e-6) << "lambda " << lambda;
    EXPECT_NEAR(res.stability_s, 0.0, 1e-12);
    EXPECT_EQ(res.stable, lambda < M_PI / 2) << "lambda " << lambda;
    EXPECT_EQ(res.status, lambda < M_PI / 2 ? FKStatus::kStable : FKStatus::kUnstable);
  }
}

// The critical length itself: the sign of the measure flips within 1e-6 of
// lambda = pi / 2 (bisection on the radius).
TEST(Stability, CriticalOverlapIsHalfPi) {
  double lo = 1.4, hi = 1.7;
  for (int k = 0; k < 40; ++k) {
    const double mid = 0.5 * (lo + hi);
    Robot r = equal_arcs(mid);
    ForwardKinematics fk(r, fine());
    const double q[2] = {0.0, M_PI};
    (fk.solve(q).stability > 0.0 ? lo : hi) = mid;
  }
  EXPECT_NEAR(0.5 * (lo + hi), M_PI / 2, 1e-6);
}

// With a straight transmission of length beta on tube 2 (s < 0), the Jacobi field
// continues linearly: det X(-beta) = cos(lambda) - beta (k_eff / k_z2) (lambda / L)
// sin(lambda), k_eff = 1 / (1/k_z1 + 1/k_z2); stability is lost before pi / 2, at
// lambda tan(lambda) = L k_z2 / (beta k_eff).
TEST(Stability, TransmissionLengthMatchesTheClosedForm) {
  const double L = 0.1, kz1 = 1.0 / (1 + kNu), kz2 = 0.6 / (1 + kNu);
  const double keff = 1.0 / (1.0 / kz1 + 1.0 / kz2);
  for (double beta : {0.02, 0.1, 0.3}) {
    for (double lambda : {0.5, 1.0, 1.3}) {
      Robot r = arcs_with_transmission(lambda, beta, L);
      ForwardKinematics fk(r, fine());
      const double q[3] = {0.0, M_PI, -beta};
      const FKResult& res = fk.solve(q);
      ASSERT_TRUE(res.converged);
      const double expected =
          std::cos(lambda) - beta * keff / kz2 * lambda / L * std::sin(lambda);
      EXPECT_NEAR(res.stability, std::min(expected, std::cos(lambda)) , 2e-8)
          << "beta " << beta << " lambda " << lambda;
    }
  }
}

// Aligned tubes are always stable: the Jacobi field grows (cosh), det X >= 1 but
// the tip value 1 is the minimum.
TEST(Stability, AlignedTubesAreStable) {
  for (double lambda : {0.5, 2.0, 4.0}) {
    Robot r = equal_arcs(lambda);
    ForwardKinematics fk(r, no_search());
    const double q[2] = {0.3, 0.3};
    const FKResult& res = fk.solve(q);
    EXPECT_NEAR(res.stability, 1.0, 1e-12);
    EXPECT_TRUE(res.stable);
  }
}

// At zero load the loaded solver's measure (same Jacobi matrix, with the backbone
// orientation) equals the unloaded one; its base determinant is det(d alpha/d psi).
TEST(Stability, AgreesWithTheLoadedSolverAtZeroLoad) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-M_PI, M_PI);
  for (const Robot& r : {twotube(), niti4(), equal_arcs(2.0)}) {
    ForwardKinematics fk(r);
    LoadedForwardKinematics loaded(r);
    TipSolver tips(r);
    const int n = r.num_tubes();
    for (int k = 0; k < 20; ++k) {
      std::vector<double> q(static_cast<size_t>(r.num_joints()), 0.0);
      for (int i = 0; i < n; ++i) q[static_cast<size_t>(i)] = U(rng);
      for (size_t j = 0; j < r.description().translations.size(); ++j) {
        const TranslationJoint& t = r.description().translations[j];
        q[static_cast<size_t>(n) + j] = t.lower + (t.upper - t.lower) * (U(rng) + M_PI) / (2 * M_PI);
      }
      const FKResult& res = fk.solve(q.data());
      ASSERT_TRUE(res.converged);
      // Warm start the loaded solver from the same branch.
      LoadedFKResult start;
      start.converged = true;
      for (int i = 0; i < n; ++i) start.twist[i] = res.twist[i];
      start.theta1 = q[0];
      const LoadedFKResult& lr = loaded.solve(q.data(), TipWrench(), &start);
      ASSERT_TRUE(lr.converged);
      LoadedDerivatives d;
      loaded.derivatives(kStability, d);
      EXPECT_NEAR(d.stability, res.stability, 1e-6 * (1.0 + std::fabs(res.stability))) << r.name();
      // The base determinant is the shooting Jacobian's, and the minimum is below it.
      TubePlacement place;
      r.place(q.data(), place);
      tips.set_offsets(place.offset);
      TipSolution sol;
      double psi[kMaxTubes];
      for (int i = 0; i < n; ++i) psi[i] = q[static_cast<size_t>(i)] - res.twist[i];
      tips.solve(psi, kTipSensitivity, sol);
      const double base = n > 1 ? angle_map_jacobian(sol, n).determinant() : 1.0;
      EXPECT_NEAR(d.base_determinant, base, 1e-6 * (1.0 + std::fabs(base)));
      // (psi recomputed from the twists differs from the solver's by rounding.)
      EXPECT_LE(res.stability, base + 1e-9);
      // The free function on a tip solver gives the same number.
      TipSolution work;
      EXPECT_NEAR(stability_measure(tips, psi, work).value, res.stability, 1e-9);
    }
  }
}

// Built-in robots cannot snap: every cold start finds exactly one stable solution.
TEST(Stability, BuiltInRobotsHaveOneStableSolution) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (const Robot& r : {dupont2010(), niti4(), twotube()}) {
    ForwardKinematics fk(r);
    for (int k = 0; k < 30; ++k) {
      std::vector<double> q(static_cast<size_t>(r.num_joints()), 0.0);
      for (int i = 0; i < r.num_tubes(); ++i) q[static_cast<size_t>(i)] = (2 * U(rng) - 1) * M_PI;
      for (size_t j = 0; j < r.description().translations.size(); ++j) {
        const TranslationJoint& t = r.description().translations[j];
        q[static_cast<size_t>(r.num_tubes()) + j] = t.lower + (t.upper - t.lower) * U(rng);
      }
      const FKResult& res = fk.solve(q.data());
      ASSERT_EQ(res.status, FKStatus::kStable) << r.name() << " " << to_string(res.status);
      EXPECT_EQ(res.stable_branches, 1) << r.name();
      EXPECT_GT(res.stability, 0.0);
      EXPECT_LE(res.stability, 1.0 + 1e-12);
    }
  }
}

// Anti-aligned beyond the bifurcation: the untwisted solution is unstable and the
// cold start finds the two mirror-image twisted ones (bistable), reporting a
// stable one; below it there is one solution.
TEST(Stability, ColdStartFindsBothStableBranches) {
  {
    Robot r = equal_arcs(2.0);
    ForwardKinematics fk(r);
    const double q[2] = {0.0, M_PI};
    const FKResult& res = fk.solve(q);
    EXPECT_EQ(res.status, FKStatus::kBistable);
    EXPECT_EQ(res.stable_branches, 2);
    EXPECT_GT(res.stability, 0.0);
    EXPECT_GT(std::fabs(res.twist[1] - res.twist[0]), 0.1);
    // A warm start from the untwisted state converges there and says unstable.
    const double none[2] = {0.0, 0.0};
    const FKResult& warm = fk.solve(q, none);
    EXPECT_TRUE(warm.converged);
    EXPECT_EQ(warm.status, FKStatus::kUnstable);
    EXPECT_FALSE(warm.stable);
  }
  {
    Robot r = equal_arcs(1.2);
    ForwardKinematics fk(r);
    const double q[2] = {0.0, M_PI};
    const FKResult& res = fk.solve(q);
    EXPECT_EQ(res.status, FKStatus::kStable);
    EXPECT_EQ(res.stable_branches, 1);
  }
}

// A quasi-static rotation (warm starts, small steps) of tube 2 through a snap: the
// tip jumps between two consecutive steps, and the fold of the tip map, where the
// measure changes sign along the branch (parametrised by the distal angle), lies
// exactly there. Between folds the branch the sweep follows stays stable.
TEST(Stability, RotationSweepJumpsWhereTheMeasureChangesSign) {
  Robot r = equal_arcs(2.2);
  ForwardKinematics fk(r);
  TipSolver tips(r);
  const double zero[2] = {0.0, 0.0};
  tips.set_offsets(zero);

  // The branch by its distal angle: alpha(psi) and the measure along it. Its
  // first sign change from psi = 0 upward is the fold.
  TipSolution work;
  auto measure_at = [&](double psi2) {
    const double psi[2] = {0.0, psi2};
    return stability_measure(tips, psi, work).value;
  };
  double a = 0.0, b = 0.0;
  for (double psi2 = 0.0; psi2 < 2 * M_PI; psi2 += 0.01) {
    if (measure_at(psi2) <= 0.0) {
      b = psi2;
      break;
    }
    a = psi2;
  }
  ASSERT_GT(b, 0.0) << "no fold: the robot does not snap";
  for (int k = 0; k < 60; ++k) {
    const double mid = 0.5 * (a + b);
    (measure_at(mid) > 0.0 ? a : b) = mid;
  }
  const double psi_fold = 0.5 * (a + b);
  measure_at(psi_fold);
  const double alpha_fold = work.alpha[1];
  // At the fold the input angle is at a maximum along the branch.
  measure_at(psi_fold - 1e-3);
  EXPECT_LT(work.alpha[1], alpha_fold);
  measure_at(psi_fold + 1e-3);
  EXPECT_LT(work.alpha[1], alpha_fold);
  ASSERT_GT(alpha_fold, 0.0);
  ASSERT_LT(alpha_fold, 2 * M_PI);

  // The sweep: theta2 from 0 upward in 1e-3 rad steps, warm started.
  const double step = 1e-3;
  double q[2] = {0.0, 0.0};
  fk.solve(q);
  Vec3 last = fk.last().position();
  double last_stability = fk.last().stability;
  double jump_at = -1.0, before = -1.0;
  for (int k = 1; q[1] < alpha_fold + 0.2; ++k) {
    q[1] = k * step;
    const FKResult& res = fk.solve_warm(q);
    ASSERT_TRUE(res.converged);
    ASSERT_TRUE(res.stable) << "theta2 " << q[1];  // quasi-static: always on a stable branch
    if ((res.position() - last).norm() > 1e-3 && jump_at < 0.0) {
      jump_at = q[1];
      before = last_stability;
    }
    last = res.position();
    last_stability = res.stability;
  }
  ASSERT_GT(jump_at, 0.0) << "the sweep never jumped";
  EXPECT_LT(jump_at - step, alpha_fold);
  EXPECT_GE(jump_at, alpha_fold);
  // Just before the jump the measure is nearly zero (it vanishes like sqrt of the
  // distance to the fold).
  EXPECT_GT(before, 0.0);
  EXPECT_LT(before, 0.1);

  // A solution of the unstable middle branch (just past the fold) converges and is
  // reported unstable, never as a plain success.
  const double past[2] = {0.0, psi_fold + 0.05};
  measure_at(past[1]);
  ASSERT_LT(work.stability, 0.0);
  const double qq[2] = {0.0, work.alpha[1]};
  const double twist[2] = {0.0, work.alpha[1] - past[1]};
  const FKResult& unstable = fk.solve(qq, twist);
  ASSERT_TRUE(unstable.converged);
  EXPECT_NEAR(unstable.twist[1] - unstable.twist[0], twist[1], 1e-8);
  EXPECT_EQ(unstable.status, FKStatus::kUnstable);
}

// The convexity measure bounds the coupling's Hessian below by its anti-aligned
// value, which two tubes curved along one overlap reach: there it equals the
// anti-aligned measure cos(lambda), with and without a transmission, and it is
// positive exactly while the pair cannot snap (lambda < pi / 2).
TEST(Convexity, TwoArcsMatchTheAntiAlignedClosedForm) {
  FKSettings settings = fine();
  for (double lambda : {0.3, 1.2, 1.55, 1.59, 2.0}) {
    Robot r = equal_arcs(lambda);
    TipSolver tips(r, settings.integration);
    const double offset[2] = {0.0, 0.0};
    tips.set_offsets(offset);
    EXPECT_NEAR(tips.convexity_measure(), std::cos(lambda), 2e-8) << "lambda " << lambda;
  }
  const double L = 0.1, kz1 = 1.0 / (1 + kNu), kz2 = 0.6 / (1 + kNu);
  const double keff = 1.0 / (1.0 / kz1 + 1.0 / kz2);
  for (double beta : {0.02, 0.1}) {
    for (double lambda : {0.5, 1.0}) {
      Robot r = arcs_with_transmission(lambda, beta, L);
      TipSolver tips(r, settings.integration);
      const double offset[2] = {0.0, -beta};
      tips.set_offsets(offset);
      const double expected = std::cos(lambda) - beta * keff / kz2 * lambda / L * std::sin(lambda);
      EXPECT_NEAR(tips.convexity_measure(), std::min(expected, std::cos(lambda)), 2e-8)
          << "beta " << beta << " lambda " << lambda;
    }
  }
}

// Where the measure is positive the solution is unique: Newton from many twists
// finds one solution, and the cold start (then a single Newton solve) returns it
// as stable with one branch. Three tubes, where the bound is not reached (no three
// tubes are pairwise anti-aligned), on the built-in robots and random joints.
TEST(Convexity, PositiveMeansOneSolutionWhateverTheStart) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int certified = 0;
  for (const Robot& r : {dupont2010(), niti4(), equal_arcs(1.2), equal_arcs(2.0)}) {
    ForwardKinematics cold(r), warm(r, no_search());
    for (int k = 0; k < 20; ++k) {
      std::vector<double> q(static_cast<size_t>(r.num_joints()), 0.0);
      for (int i = 0; i < r.num_tubes(); ++i) q[static_cast<size_t>(i)] = (2 * U(rng) - 1) * M_PI;
      for (size_t j = 0; j < r.description().translations.size(); ++j) {
        const TranslationJoint& t = r.description().translations[j];
        q[static_cast<size_t>(r.num_tubes()) + j] = t.lower + (t.upper - t.lower) * U(rng);
      }
      const FKResult res = cold.solve(q.data());
      if (!cold.tip_solver().has_unique_solution()) continue;
      ++certified;
      ASSERT_EQ(res.status, FKStatus::kStable) << r.name();
      EXPECT_EQ(res.stable_branches, 1);
      for (int start = 0; start < 12; ++start) {
        double twist[kMaxTubes] = {};
        for (int i = 0; i < r.num_tubes(); ++i) twist[i] = (2 * U(rng) - 1) * 3.0;
        const FKResult& other = warm.solve(q.data(), twist);
        if (!other.converged) continue;
        EXPECT_NEAR((other.tip.p - res.tip.p).norm(), 0.0, 1e-9) << r.name() << " start " << start;
      }
    }
  }
  EXPECT_GT(certified, 40);  // the test saw the shortcut taken
}

// The closed-form bound certifies two equal arcs up to lambda = sqrt(2), the
// Jacobi measure the rest of the way to pi / 2; beyond, nothing.
TEST(Convexity, UniqueUpToTheBifurcation) {
  const double offset[2] = {0.0, 0.0};
  for (double lambda : {0.5, 1.4, 1.45, 1.56, 1.58, 1.7}) {
    Robot r = equal_arcs(lambda);
    TipSolver tips(r);
    tips.set_offsets(offset);
    EXPECT_EQ(tips.has_unique_solution(), lambda < M_PI / 2) << "lambda " << lambda;
  }
}

// A robot that can snap is never certified where it can: at lambda = 2 the
// anti-aligned pair is bistable and the measure is negative at every rotation.
TEST(Convexity, BistableOverlapIsNotCertified) {
  Robot r = equal_arcs(2.0);
  ForwardKinematics fk(r);
  const double q[2] = {0.0, 0.1};
  fk.solve(q);
  EXPECT_LT(fk.tip_solver().convexity_measure(), 0.0);
}
