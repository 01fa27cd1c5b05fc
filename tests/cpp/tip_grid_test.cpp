#include "ctrkit/tip_grid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/LU>

#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

struct Grid {
  std::vector<double> alpha, tip, det, rotation;
};

Grid solve(const Robot& r, const std::vector<double>& psi, const std::vector<double>& tr, int threads,
           bool det = true, const IntegrationSettings& settings = {}) {
  const long rows = static_cast<long>(psi.size()) / (r.num_tubes() - 1);
  Grid g;
  g.alpha.resize(psi.size());
  g.tip.resize(static_cast<size_t>(rows) * 6);
  g.det.resize(det ? static_cast<size_t>(rows) : 0);
  g.rotation.resize(static_cast<size_t>(rows) * 9);
  solve_tip_grid(r, settings, psi.data(), tr.data(), rows, threads,
                 {g.alpha.data(), g.tip.data(), det ? g.det.data() : nullptr, g.rotation.data()});
  return g;
}

// A few hundred rows of dupont2010: psi_2, psi_3 over a turn, l3 over its range.
void rows(std::vector<double>& psi, std::vector<double>& tr) {
  for (int a = 0; a < 9; ++a)
    for (int b = 0; b < 9; ++b)
      for (int c = 0; c < 4; ++c) {
        psi.push_back(-M_PI + 2 * M_PI * a / 9);
        psi.push_back(-M_PI + 2 * M_PI * b / 9 + 0.1);
        tr.push_back(-0.075 + 0.057 * c / 3);
      }
}

}  // namespace

TEST(TipGrid, RowsEqualSingleSolvesWhateverTheThreadCount) {
  const Robot r = dupont2010();
  std::vector<double> psi, tr;
  rows(psi, tr);
  const Grid one = solve(r, psi, tr, 1);
  for (int threads : {2, 3, 0}) {
    const Grid many = solve(r, psi, tr, threads);
    EXPECT_EQ(many.alpha, one.alpha) << threads << " threads";  // bit for bit
    EXPECT_EQ(many.tip, one.tip) << threads << " threads";
    EXPECT_EQ(many.det, one.det) << threads << " threads";
    EXPECT_EQ(many.rotation, one.rotation) << threads << " threads";
  }
  // The rows run in SIMD lanes (tip_lanes.cpp): the single solve's numbers to rounding.
  TipSolver solver(r);
  TipSolution sol;
  for (size_t row = 0; row < tr.size(); row += 37) {
    solver.set_free_translations(&tr[row]);
    const double full[3] = {0.0, psi[2 * row], psi[2 * row + 1]};
    solver.solve(full, kTipShape | kTipSensitivity, sol);
    EXPECT_NEAR(one.alpha[2 * row], sol.alpha[1], 1e-14);
    EXPECT_NEAR(one.alpha[2 * row + 1], sol.alpha[2], 1e-14);
    EXPECT_NEAR(one.det[row], angle_map_jacobian(sol, 3).partialPivLu().determinant(), 1e-13);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(one.tip[6 * row + k], sol.tip.p[k], 1e-15);
      EXPECT_NEAR(one.tip[6 * row + 3 + k], sol.tip.R(k, 2), 1e-14);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(one.rotation[9 * row + 3 * k + c], sol.tip.R(k, c), 1e-14);  // row-major
    }
  }
}

// det(d alpha / d psi) against central differences of the grid's own alphas.
TEST(TipGrid, DeterminantIsThatOfTheFiniteDifferenceJacobian) {
  const Robot r = dupont2010();
  const double h = 1e-5;
  for (double l3 : {-0.075, -0.04, -0.018})
    for (double p2 : {-2.0, 0.5, 2.9})
      for (double p3 : {-1.0, 1.7}) {
        std::vector<double> psi = {p2, p3, p2 + h, p3, p2 - h, p3, p2, p3 + h, p2, p3 - h};
        const std::vector<double> tr(5, l3);
        const Grid g = solve(r, psi, tr, 1);
        Eigen::Matrix2d j;
        for (int i = 0; i < 2; ++i) {
          j(i, 0) = (g.alpha[2 * 1 + i] - g.alpha[2 * 2 + i]) / (2 * h);
          j(i, 1) = (g.alpha[2 * 3 + i] - g.alpha[2 * 4 + i]) / (2 * h);
        }
        EXPECT_NEAR(g.det[0], j.determinant(), 1e-6 * std::max(1.0, std::fabs(g.det[0])))
            << "l3 " << l3 << " psi " << p2 << ", " << p3;
        EXPECT_GT(g.det[0], 0.0);  // dupont2010 cannot snap (its fit checks this on the whole grid)
      }
}

// Without the determinant the rows are solved in SIMD lanes, grouped by the
// structure of their segment tables: random translations (many structures, and
// step counts that differ between the lanes of a group), runs of equal
// translations (a fit's slices) and a row count that leaves a partial group. Each
// row agrees with its own single solve to rounding, and its result does not
// depend on the rows it was grouped with (the thread count, the row order).
TEST(TipGrid, ShapeRowsInLanesAgreeWithSingleSolves) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (const char* name : {"dupont2010", "niti6", "niti4", "twotube"}) {
    const Robot r(shipped_robot(name));
    const int n = r.num_tubes(), u = n - 1, nf = r.num_free_translations();
    std::vector<double> psi, tr;
    const int rows = 203;
    std::vector<double> t(static_cast<size_t>(nf));
    for (int row = 0; row < rows; ++row) {
      if (row < 120 || row % 9 == 0)  // otherwise the row before's translations
        for (int j = 0; j < nf; ++j) {
          const TranslationJoint& tj = r.description().translations[static_cast<size_t>(r.free_translations()[j])];
          t[static_cast<size_t>(j)] = tj.lower + (tj.upper - tj.lower) * U(rng);
        }
      for (int i = 0; i < u; ++i) psi.push_back(M_PI * (2.0 * U(rng) - 1.0));
      tr.insert(tr.end(), t.begin(), t.end());
    }
    const Grid one = solve(r, psi, tr, 1, false);
    TipSolver solver(r);
    TipSolution sol;
    double worst_position = 0.0, worst_angle = 0.0;
    for (int row = 0; row < rows; ++row) {
      solver.set_free_translations(&tr[static_cast<size_t>(row * nf)]);
      double full[kMaxTubes] = {};
      for (int i = 1; i < n; ++i) full[i] = psi[static_cast<size_t>(row * u + i - 1)];
      solver.solve(full, kTipShape, sol);
      for (int i = 1; i < n; ++i)
        worst_angle = std::max(worst_angle, std::fabs(one.alpha[static_cast<size_t>(row * u + i - 1)] - sol.alpha[i]));
      for (int k = 0; k < 3; ++k) {
        worst_position = std::max(worst_position, std::fabs(one.tip[static_cast<size_t>(6 * row + k)] - sol.tip.p[k]));
        for (int c = 0; c < 3; ++c)
          worst_angle = std::max(worst_angle, std::fabs(one.rotation[static_cast<size_t>(9 * row + 3 * k + c)] -
                                                        sol.tip.R(k, c)));
      }
    }
    EXPECT_LT(worst_position, 1e-13) << name;  // m
    EXPECT_LT(worst_angle, 1e-12) << name;
    for (int threads : {2, 3}) {
      const Grid many = solve(r, psi, tr, threads, false);
      EXPECT_EQ(many.alpha, one.alpha) << name << ", " << threads << " threads";  // bit for bit
      EXPECT_EQ(many.rotation, one.rotation) << name << ", " << threads << " threads";
    }
    // The rows in the reverse order: other groups, the same results.
    std::vector<double> rpsi, rtr;
    for (int row = rows; row-- > 0;) {
      rpsi.insert(rpsi.end(), psi.begin() + row * u, psi.begin() + (row + 1) * u);
      rtr.insert(rtr.end(), tr.begin() + row * nf, tr.begin() + (row + 1) * nf);
    }
    const Grid back = solve(r, rpsi, rtr, 1, false);
    for (int row = 0; row < rows; ++row)
      for (int k = 0; k < 6; ++k)
        EXPECT_EQ(back.tip[static_cast<size_t>(6 * (rows - 1 - row) + k)], one.tip[static_cast<size_t>(6 * row + k)])
            << name << " row " << row;
  }
}

// Rows whose table has a sixth-order segment take the single-configuration pass.
TEST(TipGrid, SixthOrderRowsAreSingleSolves) {
  const Robot r = dupont2010();
  std::vector<double> psi, tr;
  rows(psi, tr);
  IntegrationSettings s;
  s.order = 6;
  const Grid g = solve(r, psi, tr, 1, false, s);
  TipSolver solver(r, s);
  TipSolution sol;
  for (size_t row = 0; row < tr.size(); row += 11) {
    solver.set_free_translations(&tr[row]);
    const double full[3] = {0.0, psi[2 * row], psi[2 * row + 1]};
    solver.solve(full, kTipShape, sol);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(g.tip[6 * row + k], sol.tip.p[k]);
  }
}
