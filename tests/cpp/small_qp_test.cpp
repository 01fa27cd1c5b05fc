#include "ctrkit/small_qp.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <random>

using namespace ctrkit;

namespace {

// The optimum by enumeration: every subset of rows as equalities (KKT system),
// keep the feasible points with non-negative multipliers; the best objective wins.
bool brute_force(const JointMatrix& H, const JointVector& g, const SmallQP& qp, JointVector& best) {
  const int n = qp.n, m = qp.m;
  double best_f = INFINITY;
  for (int mask = 0; mask < (1 << m); ++mask) {
    int q = 0, rows[32];
    for (int k = 0; k < m; ++k)
      if (mask & (1 << k)) rows[q++] = k;
    if (q > n) continue;
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + q, n + q);
    Eigen::VectorXd rhs(n + q);
    K.topLeftCorner(n, n) = H;
    for (int c = 0; c < q; ++c) {
      K.block(0, n + c, n, 1) = -qp.a.col(rows[c]).head(n);
      K.block(n + c, 0, 1, n) = qp.a.col(rows[c]).head(n).transpose();
      rhs[n + c] = qp.b[rows[c]];
    }
    rhs.head(n) = -g;
    Eigen::FullPivLU<Eigen::MatrixXd> lu(K);
    if (!lu.isInvertible()) continue;
    const Eigen::VectorXd sol = lu.solve(rhs);
    bool ok = true;
    for (int c = 0; c < q; ++c) ok = ok && sol[n + c] >= -1e-10;
    for (int k = 0; k < m; ++k) ok = ok && qp.a.col(k).head(n).dot(sol.head(n)) >= qp.b[k] - 1e-9;
    if (!ok) continue;
    const Eigen::VectorXd x = sol.head(n);
    const double f = 0.5 * x.dot(H * x) + g.dot(x);
    if (f < best_f) {
      best_f = f;
      best = x;
    }
  }
  return std::isfinite(best_f);
}

}  // namespace

TEST(SmallQP, MatchesEnumerationOfActiveSets) {
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0.0, 1.0);
  int solved = 0, infeasible = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 2 + trial % 3, m = 2 + trial % 6;
    Eigen::MatrixXd B(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) B(i, j) = N(rng);
    const JointMatrix H = B * B.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
    JointVector g(n);
    for (int i = 0; i < n; ++i) g[i] = N(rng);
    SmallQP qp;
    qp.reset(n);
    for (int k = 0; k < m; ++k) {
      double row[kMaxJoints];
      for (int i = 0; i < n; ++i) row[i] = N(rng);
      qp.add_row(row, N(rng) + (trial % 7 == 0 ? 2.0 : -0.5));
    }
    JointVector expect;
    const bool feasible = brute_force(H, g, qp, expect);
    const QPStatus st = qp.solve(H, g.data());
    if (feasible) {
      ASSERT_EQ(st, QPStatus::kSolved) << "trial " << trial;
      for (int i = 0; i < n; ++i) EXPECT_NEAR(qp.x[i], expect[i], 1e-8) << "trial " << trial;
      ++solved;
    } else {
      EXPECT_EQ(st, QPStatus::kInfeasible) << "trial " << trial;
      EXPECT_GE(qp.blocking, 0);
      ++infeasible;
    }
  }
  EXPECT_GT(solved, 100);
  EXPECT_GT(infeasible, 5);
}

TEST(SmallQP, BoundsAndAContradiction) {
  // min (x - 3)^2 + (y - 3)^2 subject to 0 <= x, y <= 1 and x + y <= 1.5.
  SmallQP qp;
  qp.reset(2);
  qp.add_bound(0, 0.0, +1);
  qp.add_bound(0, 1.0, -1);
  qp.add_bound(1, 0.0, +1);
  qp.add_bound(1, 1.0, -1);
  const double row[2] = {-1.0, -1.0};
  qp.add_row(row, -1.5);
  const JointMatrix H = 2.0 * JointMatrix::Identity(2, 2);
  const double g[2] = {-6.0, -6.0};
  ASSERT_EQ(qp.solve(H, g), QPStatus::kSolved);
  EXPECT_NEAR(qp.x[0], 0.75, 1e-12);
  EXPECT_NEAR(qp.x[1], 0.75, 1e-12);
  // x + y >= 2.5 cannot hold in the box.
  const double up[2] = {1.0, 1.0};
  qp.add_row(up, 2.5);
  EXPECT_EQ(qp.solve(H, g), QPStatus::kInfeasible);
}
