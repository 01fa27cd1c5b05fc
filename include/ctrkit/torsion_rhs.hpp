// The torsionally compliant model of concentric tubes (Dupont et al. 2010, eq. 3-5),
// written with the absolute tube angles theta_i (measured from the non-twisting
// Bishop frame) and the torsional moments m_i = k_z,i u_iz as state.
//
//   u_b        = sum_j k_xy,j kappa_j (-sin theta_j, cos theta_j) / sum_j k_xy,j
//   dtheta_i   = m_i / k_z,i
//   dm_i       = k_xy,i kappa_i u_ix,      u_ix = cos theta_i u_bx + sin theta_i u_by
//
// The moment (not u_z) is the state because it stays continuous where a tube's
// stiffness jumps. Everything here is inline and allocation-free: it is the
// innermost loop of every solver.
#pragma once

#include <cmath>

#include "ctrkit/fast_math.hpp"
#include "ctrkit/segments.hpp"

namespace ctrkit {

/// Torsion state of the tubes present in one segment, indexed like Segment::tube.
struct TorsionState {
  double theta[kMaxTubes];
  double moment[kMaxTubes];
};

/// Derivatives of the torsion state with respect to the tip angles psi_k
/// (columns), for Newton shooting.
struct TorsionSensitivity {
  double theta[kMaxTubes][kMaxTubes];   // [tube][column]
  double moment[kMaxTubes][kMaxTubes];
};

/// Evaluates d(state)/ds in a bending segment and the common curvature u_b (x, y).
/// With `sens`, also the variational equations d(sens)/ds = A(state) sens for
/// `columns` columns.
template <bool kWithSensitivity>
inline void torsion_rhs(const Segment& seg, const TorsionState& y, TorsionState& dy,
                        double ub[2], int columns = 0, const TorsionSensitivity* sens = nullptr,
                        TorsionSensitivity* dsens = nullptr) {
  const int n = seg.count;
  double sn[kMaxTubes], cs[kMaxTubes];
  double ubx = 0.0, uby = 0.0;
  for (int c = 0; c < n; ++c) {
    fast_sincos(y.theta[c], sn[c], cs[c]);
    ubx -= seg.kk_over_K[c] * sn[c];
    uby += seg.kk_over_K[c] * cs[c];
  }
  ub[0] = ubx;
  ub[1] = uby;
  for (int c = 0; c < n; ++c) {
    dy.theta[c] = y.moment[c] * seg.inv_kz[c];
    dy.moment[c] = seg.kk[c] * (cs[c] * ubx + sn[c] * uby);
  }
  if constexpr (kWithSensitivity) {
    // d(dm_i)/d(theta_j) = kk_i [delta_ij u_iy - (kk_j / K) cos(theta_i - theta_j)]
    double uiy[kMaxTubes];
    for (int c = 0; c < n; ++c) uiy[c] = cs[c] * uby - sn[c] * ubx;
    for (int k = 0; k < columns; ++k) {
      double sum_c = 0.0, sum_s = 0.0;
      for (int j = 0; j < n; ++j) {
        sum_c += seg.kk_over_K[j] * cs[j] * sens->theta[j][k];
        sum_s += seg.kk_over_K[j] * sn[j] * sens->theta[j][k];
      }
      for (int c = 0; c < n; ++c) {
        dsens->theta[c][k] = sens->moment[c][k] * seg.inv_kz[c];
        dsens->moment[c][k] =
            seg.kk[c] * (uiy[c] * sens->theta[c][k] - (cs[c] * sum_c + sn[c] * sum_s));
      }
    }
  }
}

/// Common bending curvature u_b (x, y) for given angles of the present tubes.
inline void bending_curvature(const Segment& seg, const double* theta, double ub[2]) {
  double ubx = 0.0, uby = 0.0;
  for (int c = 0; c < seg.count; ++c) {
    double sn, cs;
    fast_sincos(theta[c], sn, cs);
    ubx -= seg.kk_over_K[c] * sn;
    uby += seg.kk_over_K[c] * cs;
  }
  ub[0] = ubx;
  ub[1] = uby;
}

}  // namespace ctrkit
