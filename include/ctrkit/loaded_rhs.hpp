// The concentric-tube model under a tip wrench (docs/loads.md), in the state form
// of torsion_rhs.hpp with the load carried as two more vectors, all in the Bishop
// (non-twisting) frame of the backbone at s:
//
//   f = R^T F                      the internal force (F everywhere: no distributed load)
//   w = R^T (M + (p_tip - p) x F)  the total internal moment
//
//   u_b       = (w_xy + sum_j k_xy,j kappa_j (-sin theta_j, cos theta_j)) / sum_j k_xy,j
//   dtheta_i  = m_i / k_z,i
//   dm_i      = k_xy,i kappa_i (cos theta_i u_bx + sin theta_i u_by)
//   df        = -u x f,            dw = -u x w - e_z x f,      u = (u_bx, u_by, 0)
//
// The torsion equations keep their unloaded form; the load enters through u_b.
// The sum of the torsional moments equals w_z (it is conserved by these equations,
// so only the tip condition sets it). Every quantity is a moment or a force,
// continuous where stiffness or precurvature jump.
//
// Variations (one column each) of this state obey the linearised equations,
// integrated by the same RK4 stages as the state, so that they are the exact
// derivative of the discrete map. (The backbone's variation follows the Magnus
// steps in loaded_kinematics.cpp, for the same reason.)
//
// Flat layouts (m = tubes present): state [theta(m), m(m), f(3), w(3)];
// variations row-major with the fixed stride kMaxLoadColumns. Inline and
// allocation-free: the innermost loop of the solver.
#pragma once

#include <cmath>

#include "ctrkit/fast_math.hpp"
#include "ctrkit/segments.hpp"

namespace ctrkit {

/// Largest number of variation columns of a loaded pass: the distal angles, the
/// tip rotation (3), the force and moment (6) and one per translation joint.
inline constexpr int kMaxLoadColumns = 2 * kMaxTubes + 9;
/// Largest flat state (angles, moments, f, w).
inline constexpr int kMaxLoadState = 2 * kMaxTubes + 6;

/// Constant parameters of one stretch of the loaded model (a segment, or the
/// stretch a moving section boundary sweeps, for the translation derivatives).
struct LoadedParams {
  int count = 0;
  bool bending = false;  ///< s >= 0; otherwise the tubes only twist
  double inv_kz[kMaxTubes];
  double kk[kMaxTubes];         ///< k_xy kappa (0 where not bending)
  double kk_over_K[kMaxTubes];  ///< k_xy kappa / K
  double inv_K = 0.0;           ///< 1 / K, K = sum of k_xy of the present tubes
};

/// The parameters of a segment (its tubes in the segment's order).
inline void loaded_params(const Segment& seg, LoadedParams& p) {
  p.count = seg.count;
  p.bending = seg.bending;
  double K = 0.0;
  for (int c = 0; c < seg.count; ++c) {
    p.inv_kz[c] = seg.inv_kz[c];
    p.kk[c] = seg.kk[c];
    p.kk_over_K[c] = seg.kk_over_K[c];
    K += seg.section[c]->bending_stiffness;
  }
  p.inv_K = K > 0.0 ? 1.0 / K : 0.0;
}

/// d(state)/ds and u_b (x, y). In a twisting-only stretch u_b = 0 and only the
/// angles move. With kVariation also d(variation)/ds for `columns` columns.
template <bool kVariation>
inline void loaded_rhs(const LoadedParams& p, const double* y, double* dy, double ub[2],
                       int columns = 0, const double* S = nullptr, double* dS = nullptr) {
  const int m = p.count;
  const int iF = 2 * m, iW = 2 * m + 3, D = 2 * m + 6;
  constexpr int L = kMaxLoadColumns;
  if (!p.bending) {
    for (int c = 0; c < m; ++c) {
      dy[c] = y[m + c] * p.inv_kz[c];
      dy[m + c] = 0.0;
    }
    for (int k = 0; k < 6; ++k) dy[iF + k] = 0.0;
    ub[0] = ub[1] = 0.0;
    if constexpr (kVariation) {
      for (int r = 0; r < D; ++r)
        for (int k = 0; k < columns; ++k) dS[r * L + k] = 0.0;
      for (int c = 0; c < m; ++c)
        for (int k = 0; k < columns; ++k) dS[c * L + k] = S[(m + c) * L + k] * p.inv_kz[c];
    }
    return;
  }
  double sn[kMaxTubes], cs[kMaxTubes];
  // The same summation order as torsion_rhs: with no load the angles are
  // integrated bit for bit as by the unloaded solver.
  double ubx = y[iW] * p.inv_K, uby = y[iW + 1] * p.inv_K;
  for (int c = 0; c < m; ++c) {
    fast_sincos(y[c], sn[c], cs[c]);
    ubx -= p.kk_over_K[c] * sn[c];
    uby += p.kk_over_K[c] * cs[c];
  }
  ub[0] = ubx;
  ub[1] = uby;
  for (int c = 0; c < m; ++c) {
    dy[c] = y[m + c] * p.inv_kz[c];
    dy[m + c] = p.kk[c] * (cs[c] * ubx + sn[c] * uby);
  }
  const double fx = y[iF], fy = y[iF + 1], fz = y[iF + 2];
  const double wx = y[iW], wy = y[iW + 1], wz = y[iW + 2];
  dy[iF] = -uby * fz;
  dy[iF + 1] = ubx * fz;
  dy[iF + 2] = -(ubx * fy - uby * fx);
  dy[iW] = -uby * wz + fy;
  dy[iW + 1] = ubx * wz - fx;
  dy[iW + 2] = -(ubx * wy - uby * wx);
  if constexpr (kVariation) {
    double uiy[kMaxTubes];
    for (int c = 0; c < m; ++c) uiy[c] = cs[c] * uby - sn[c] * ubx;
    for (int k = 0; k < columns; ++k) {
      double dux = S[iW * L + k] * p.inv_K, duy = S[(iW + 1) * L + k] * p.inv_K;
      for (int c = 0; c < m; ++c) {
        dux -= p.kk_over_K[c] * cs[c] * S[c * L + k];
        duy -= p.kk_over_K[c] * sn[c] * S[c * L + k];
      }
      for (int c = 0; c < m; ++c) {
        dS[c * L + k] = S[(m + c) * L + k] * p.inv_kz[c];
        dS[(m + c) * L + k] =
            p.kk[c] * (uiy[c] * S[c * L + k] + cs[c] * dux + sn[c] * duy);
      }
      const double dfx = S[iF * L + k], dfy = S[(iF + 1) * L + k], dfz = S[(iF + 2) * L + k];
      const double dwx = S[iW * L + k], dwy = S[(iW + 1) * L + k], dwz = S[(iW + 2) * L + k];
      // d(-u x f) = -du x f - u x df, with u and du in the x-y plane.
      dS[iF * L + k] = -duy * fz - uby * dfz;
      dS[(iF + 1) * L + k] = dux * fz + ubx * dfz;
      dS[(iF + 2) * L + k] = -(dux * fy - duy * fx) - (ubx * dfy - uby * dfx);
      dS[iW * L + k] = -duy * wz - uby * dwz + dfy;
      dS[(iW + 1) * L + k] = dux * wz + ubx * dwz - dfx;
      dS[(iW + 2) * L + k] = -(dux * wy - duy * wx) - (ubx * dwy - uby * dwx);
    }
  }
}

/// u_b (x, y) from the angles of the present tubes and the internal moment w:
/// the backbone curvature at a point where only these are known (the middle
/// node of the backbone step).
inline void loaded_curvature(const LoadedParams& p, const double* theta, const double* w,
                             double ub[2]) {
  double ubx = w[0] * p.inv_K, uby = w[1] * p.inv_K;
  for (int c = 0; c < p.count; ++c) {
    double sn, cs;
    fast_sincos(theta[c], sn, cs);
    ubx -= p.kk_over_K[c] * sn;
    uby += p.kk_over_K[c] * cs;
  }
  ub[0] = ubx;
  ub[1] = uby;
}

/// Variation of u_b for `columns` columns at angles theta, from the variations of
/// the angles (rows dtheta[c * kMaxLoadColumns + k]) and of w (rows dw[j * ...]).
inline void loaded_curvature_variation(const LoadedParams& p, const double* theta,
                                       const double* dtheta, const double* dw, int columns,
                                       double* dux, double* duy) {
  constexpr int L = kMaxLoadColumns;
  for (int k = 0; k < columns; ++k) {
    dux[k] = dw[k] * p.inv_K;
    duy[k] = dw[L + k] * p.inv_K;
  }
  for (int c = 0; c < p.count; ++c) {
    double sn, cs;
    fast_sincos(theta[c], sn, cs);
    const double a = p.kk_over_K[c] * cs, b = p.kk_over_K[c] * sn;
    for (int k = 0; k < columns; ++k) {
      dux[k] -= a * dtheta[c * L + k];
      duy[k] -= b * dtheta[c * L + k];
    }
  }
}

}  // namespace ctrkit
