#include "ctrkit/tip_grid.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <Eigen/LU>

#include "test_robots.hpp"

using namespace ctrkit;
using namespace ctrkit::testing;

namespace {

struct Grid {
  std::vector<double> alpha, tip, det;
};

Grid solve(const Robot& r, const std::vector<double>& psi, const std::vector<double>& tr, int threads) {
  const long rows = static_cast<long>(psi.size()) / (r.num_tubes() - 1);
  Grid g;
  g.alpha.resize(psi.size());
  g.tip.resize(static_cast<size_t>(rows) * 6);
  g.det.resize(static_cast<size_t>(rows));
  solve_tip_grid(r, IntegrationSettings(), psi.data(), tr.data(), rows, threads,
                 {g.alpha.data(), g.tip.data(), g.det.data()});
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

TEST(TipGrid, ParallelForCoversEveryIndexOnceAndRethrows) {
  for (long count : {0L, 1L, 7L, 1000L})
    for (int threads : {1, 2, 3, 8, 0}) {
      std::vector<std::atomic<int>> hits(static_cast<size_t>(count));
      parallel_for(count, threads, [&](long begin, long end) {
        EXPECT_LE(0, begin);
        EXPECT_LE(begin, end);
        EXPECT_LE(end, count);
        for (long i = begin; i < end; ++i) hits[static_cast<size_t>(i)]++;
      });
      for (long i = 0; i < count; ++i) EXPECT_EQ(hits[static_cast<size_t>(i)].load(), 1) << i;
    }
  EXPECT_THROW(parallel_for(100, 3,
                            [](long begin, long) {
                              if (begin > 0) throw std::runtime_error("chunk failed");
                            }),
               std::runtime_error);
}
