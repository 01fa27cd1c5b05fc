// Small dense matrices whose size is known only at run time but bounded by the
// number of tubes or joints. Eigen keeps them on the stack (fixed maximum size),
// so the solvers' hot paths never allocate.
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Core>

#include "ctrkit/robot.hpp"

namespace ctrkit {

/// Largest number of joints (a rotation and a translation per tube).
inline constexpr int kMaxJoints = 2 * kMaxTubes;

using TubeMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxTubes, kMaxTubes>;
using TubeVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxTubes, 1>;
using JointMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxJoints>;
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxJoints, 1>;

/// max_i |v_i| over n values (0 for none).
inline double max_abs(const double* v, int n) {
  double m = 0.0;
  for (int i = 0; i < n; ++i) m = std::max(m, std::fabs(v[i]));
  return m;
}

/// sum_i v_i^2 over n values.
inline double norm2(const double* v, int n) {
  double s = 0.0;
  for (int i = 0; i < n; ++i) s += v[i] * v[i];
  return s;
}

/// Whether all n values are finite.
inline bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

/// Copies three values (a point, a vector) between plain arrays.
inline void copy3(const double* from, double* to) {
  for (int k = 0; k < 3; ++k) to[k] = from[k];
}

/// Determinant of the n x n matrix a (row-major, rows kMaxTubes apart), which it
/// overwrites: Gaussian elimination with partial pivoting. For the Jacobi tests,
/// which take one after every integration step: an Eigen LU of a run-time-sized
/// matrix costs several times more at these sizes.
inline double small_determinant(double (*a)[kMaxTubes], int n) {
  double det = 1.0;
  for (int k = 0; k < n; ++k) {
    int p = k;
    for (int i = k + 1; i < n; ++i)
      if (std::fabs(a[i][k]) > std::fabs(a[p][k])) p = i;
    if (a[p][k] == 0.0) return 0.0;
    if (p != k) {
      for (int j = k; j < n; ++j) std::swap(a[k][j], a[p][j]);
      det = -det;
    }
    det *= a[k][k];
    const double inv = 1.0 / a[k][k];
    for (int i = k + 1; i < n; ++i) {
      const double f = a[i][k] * inv;
      for (int j = k + 1; j < n; ++j) a[i][j] -= f * a[k][j];
    }
  }
  return det;
}

}  // namespace ctrkit
