// A small dense convex quadratic program with inequality constraints,
//
//   minimise 0.5 x^T H x + g^T x   subject to   a_k^T x >= b_k   (k = 1..m),
//
// H symmetric positive definite, x of at most kMaxJoints entries, at most
// kMaxQPRows constraints. Solved by the dual active-set method of Goldfarb and
// Idnani (Math. Programming 27, 1983): start at the unconstrained minimum, add the
// most violated constraint, move along the primal/dual directions, drop a
// constraint whose multiplier would turn negative. It needs no feasible start and
// proves infeasibility (a violated constraint that no step can satisfy). The
// active-set quantities are recomputed from a Cholesky factor of H at each
// change (the problems are tiny: joints of one robot, a few coupled limits), on
// fixed-maximum-size Eigen matrices: nothing allocates.
//
// Used for the joint limits and the coupled limits of a robot: projecting a joint
// vector onto them (Robot::project_joints), checking that a robot's limits admit
// any joint vector, and the constrained Levenberg-Marquardt step of the exact IK.
#pragma once

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "ctrkit/small_matrix.hpp"

namespace ctrkit {

/// Largest number of inequality rows: two bounds per joint and two coupled
/// limits per neighbouring pair of tubes.
inline constexpr int kMaxQPRows = 2 * kMaxJoints + 2 * kMaxTubes;

using QPRowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxQPRows>;
using QPActiveMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxJoints>;

enum class QPStatus { kSolved, kInfeasible, kIterations };

/// Constraint rows and the solution of one problem; reuse for many.
struct SmallQP {
  int n = 0;   ///< variables
  int m = 0;   ///< constraint rows
  QPRowMatrix a;  ///< n x m, column k = a_k
  double b[kMaxQPRows] = {};
  /// Result: x, the multipliers of the active rows, and on infeasibility the
  /// row that could not be satisfied (`blocking`) and the active rows then.
  double x[kMaxJoints] = {};
  int active[kMaxJoints] = {};
  double multiplier[kMaxJoints] = {};
  int num_active = 0;
  int blocking = -1;
  int iterations = 0;

  void reset(int variables) {
    n = variables;
    m = 0;
    a.setZero(variables, kMaxQPRows);
  }
  /// Adds a_k^T x >= b_k with a_k given densely (n values); returns its index.
  int add_row(const double* coef, double bound) {
    for (int i = 0; i < n; ++i) a(i, m) = coef[i];
    b[m] = bound;
    return m++;
  }
  /// Adds x_i >= lo (sign = +1) or x_i <= hi given as -x_i >= -hi (sign = -1).
  int add_bound(int i, double value, int sign) {
    for (int r = 0; r < n; ++r) a(r, m) = 0.0;
    a(i, m) = sign;
    b[m] = sign * value;
    return m++;
  }

  /// Solves for H (n x n, SPD) and g. `tolerance`: a row counts as satisfied
  /// when a_k^T x >= b_k - tolerance.
  QPStatus solve(const JointMatrix& H, const double* g, double tolerance = 1e-14) {
    const Eigen::LLT<JointMatrix> llt(H);
    num_active = 0;
    blocking = -1;
    iterations = 0;
    if (llt.info() != Eigen::Success) return QPStatus::kIterations;
    const JointMatrix L = llt.matrixL();
    JointVector gv(n);
    for (int i = 0; i < n; ++i) gv[i] = g[i];
    JointVector xv = -llt.solve(gv);
    bool in_active[kMaxQPRows] = {};
    // Row scales for the tolerance and the choice of the most violated row.
    double scale[kMaxQPRows];
    for (int k = 0; k < m; ++k) scale[k] = std::max(a.col(k).head(n).norm(), 1e-300);
    const int max_iterations = 4 * (m + n) + 10;
    while (iterations++ < max_iterations) {
      // Step 1: the most violated row (relative to its norm).
      int p = -1;
      double worst = 0.0;
      for (int k = 0; k < m; ++k) {
        if (in_active[k]) continue;
        const double s = (a.col(k).head(n).dot(xv) - b[k]) / scale[k];
        if (s < -tolerance && s < worst) {
          worst = s;
          p = k;
        }
      }
      if (p < 0) {
        for (int i = 0; i < n; ++i) x[i] = xv[i];
        return QPStatus::kSolved;
      }
      double up = 0.0;  // multiplier of p while it is being added
      // Step 2: move until p is satisfied, dropping rows that block.
      while (true) {
        if (iterations++ > max_iterations) return QPStatus::kIterations;
        const int q = num_active;
        // M = L^-1 N (active normals), v = L^-1 a_p.
        QPActiveMatrix M(n, q);
        for (int c = 0; c < q; ++c) M.col(c) = L.triangularView<Eigen::Lower>().solve(a.col(active[c]).head(n));
        const JointVector v = L.triangularView<Eigen::Lower>().solve(a.col(p).head(n));
        JointVector r(q);
        JointVector w = v;
        if (q > 0) {
          const QPActiveMatrix MtM = M.transpose() * M;
          const Eigen::LDLT<QPActiveMatrix> ldlt(MtM);
          r = ldlt.solve(M.transpose() * v);
          w = v - M * r;
        }
        // Primal direction z = L^-T w; z^T a_p = |w|^2.
        const double zn = w.squaredNorm();
        const bool no_primal = zn <= 1e-24 * std::max(v.squaredNorm(), 1e-300);
        // Partial step: the first active row whose multiplier reaches zero.
        double t1 = INFINITY;
        int drop = -1;
        for (int c = 0; c < q; ++c)
          if (r[c] > 1e-14) {
            const double t = multiplier[c] / r[c];
            if (t < t1) {
              t1 = t;
              drop = c;
            }
          }
        const double s_p = a.col(p).head(n).dot(xv) - b[p];
        const double t2 = no_primal ? INFINITY : -s_p / zn;
        const double t = std::min(t1, t2);
        if (!std::isfinite(t)) {
          blocking = p;
          return QPStatus::kInfeasible;
        }
        if (!no_primal) xv += t * JointVector(L.transpose().triangularView<Eigen::Upper>().solve(w));
        for (int c = 0; c < q; ++c) multiplier[c] -= t * r[c];
        up += t;
        if (t == t2) {  // full step: p joins the active set
          active[num_active] = p;
          multiplier[num_active] = up;
          ++num_active;
          in_active[p] = true;
          break;
        }
        // Partial step: drop the blocking row and try again.
        in_active[active[drop]] = false;
        for (int c = drop; c + 1 < num_active; ++c) {
          active[c] = active[c + 1];
          multiplier[c] = multiplier[c + 1];
        }
        --num_active;
      }
    }
    return QPStatus::kIterations;
  }
};

}  // namespace ctrkit
