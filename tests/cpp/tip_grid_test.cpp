#include "ctrkit/tip_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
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

Grid solve(const Robot& r, const std::vector<double>& psi, const std::vector<double>& tr, int threads) {
  const long rows = static_cast<long>(psi.size()) / (r.num_tubes() - 1);
  Grid g;
  g.alpha.resize(psi.size());
  g.tip.resize(static_cast<size_t>(rows) * 6);
  g.det.resize(static_cast<size_t>(rows));
  g.rotation.resize(static_cast<size_t>(rows) * 9);
  solve_tip_grid(r, IntegrationSettings(), psi.data(), tr.data(), rows, threads,
                 {g.alpha.data(), g.tip.data(), g.det.data(), g.rotation.data()});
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
  TipSolver solver(r);
  TipSolution sol;
  for (size_t row = 0; row < tr.size(); row += 37) {
    solver.set_free_translations(&tr[row]);
    const double full[3] = {0.0, psi[2 * row], psi[2 * row + 1]};
    solver.solve(full, kTipShape, sol);
    EXPECT_EQ(one.alpha[2 * row], sol.alpha[1]);
    EXPECT_EQ(one.alpha[2 * row + 1], sol.alpha[2]);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(one.tip[6 * row + k], sol.tip.p[k]);
      EXPECT_EQ(one.tip[6 * row + 3 + k], sol.tip.R(k, 2));
      for (int c = 0; c < 3; ++c) EXPECT_EQ(one.rotation[9 * row + 3 * k + c], sol.tip.R(k, c));  // row-major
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
