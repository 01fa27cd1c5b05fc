#include "ctrkit/tip_ivp.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>

#include "ctrkit/backbone_step.hpp"

namespace ctrkit {
namespace {

// Full per-tube state during a pass (indexed by tube).
struct PassState {
  double theta[kMaxTubes];
  double moment[kMaxTubes];
  double dtheta[kMaxTubes][kMaxTubes];
  double dmoment[kMaxTubes][kMaxTubes];
};

// det X(s): rows out.dproximal (identity for a tube not yet reached, its
// proximal value for a tube already passed), the present tubes' rows from the
// compact variations `rows` (tube seg.tube[c] -> rows[c]) moved by `t` along
// their rate -dmoment / k_z (t = 0 inside a coupled segment).
double jacobi_det(const TipSolution& out, const Segment& seg, const TorsionSensitivity& sy,
                  int n, double t) {
  double X[kMaxTubes][kMaxTubes];
  for (int i = 0; i < n; ++i)
    for (int col = 0; col < n; ++col) X[i][col] = out.dproximal[i][col];
  for (int c = 0; c < seg.count; ++c)
    for (int col = 0; col < n; ++col)
      X[seg.tube[c]][col] = sy.theta[c][col] - t * sy.moment[c][col] * seg.inv_kz[c];
  return small_determinant(X, n);
}

// Butcher's sixth-order explicit Runge-Kutta method with seven stages (1964):
// nodes 0, 1/3, 2/3, 1/3, 1/2, 1/2, 1; stage i uses the first i stages.
constexpr int kRK6Stages = 7;
constexpr double kRK6A[kRK6Stages][kRK6Stages - 1] = {
    {},
    {1.0 / 3.0},
    {0.0, 2.0 / 3.0},
    {1.0 / 12.0, 1.0 / 3.0, -1.0 / 12.0},
    {-1.0 / 16.0, 9.0 / 8.0, -3.0 / 16.0, -3.0 / 8.0},
    {0.0, 9.0 / 8.0, -3.0 / 8.0, -3.0 / 4.0, 1.0 / 2.0},
    {9.0 / 44.0, -9.0 / 11.0, 63.0 / 44.0, 18.0 / 11.0, 0.0, -16.0 / 11.0}};
constexpr double kRK6B[kRK6Stages] = {11.0 / 120.0, 0.0, 27.0 / 40.0, 27.0 / 40.0,
                                      -4.0 / 15.0, -4.0 / 15.0, 11.0 / 120.0};

// y + hs sum_j coef[j] k[j] over `count` stages (and the same for the variations).
template <bool kSens>
inline void rk_point(int m, int columns, const TorsionState& y, const TorsionSensitivity& sy, double hs,
                     const double* coef, int count, const TorsionState* k, const TorsionSensitivity* sk,
                     TorsionState& out, TorsionSensitivity& sout) {
  for (int c = 0; c < m; ++c) {
    double th = y.theta[c], mo = y.moment[c];
    for (int j = 0; j < count; ++j) {
      th += hs * coef[j] * k[j].theta[c];
      mo += hs * coef[j] * k[j].moment[c];
    }
    out.theta[c] = th;
    out.moment[c] = mo;
    if constexpr (kSens)
      for (int col = 0; col < columns; ++col) {
        double st = sy.theta[c][col], sm = sy.moment[c][col];
        for (int j = 0; j < count; ++j) {
          st += hs * coef[j] * sk[j].theta[c][col];
          sm += hs * coef[j] * sk[j].moment[c][col];
        }
        sout.theta[c][col] = st;
        sout.moment[c][col] = sm;
      }
  }
}

// The angles at fraction t of a step from its top (t = 0) to its bottom (t = 1), by
// the quintic Hermite interpolant of the angle and its first two derivatives at
// both ends (dtheta/ds = m / k_z, d2theta/ds2 = (dm/ds) / k_z): error O(h^6), which
// the sixth-order Magnus step needs at its nodes.
inline void hermite_angles(const Segment& seg, double hs, double t, const TorsionState& top,
                           const TorsionState& dtop, const TorsionState& bot, const TorsionState& dbot,
                           double* theta) {
  const double t2 = t * t, t3 = t2 * t, t4 = t3 * t, t5 = t4 * t;
  const double h0 = 1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5, h1 = t - 6.0 * t3 + 8.0 * t4 - 3.0 * t5;
  const double h2 = 0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5), h3 = 10.0 * t3 - 15.0 * t4 + 6.0 * t5;
  const double h4 = -4.0 * t3 + 7.0 * t4 - 3.0 * t5, h5 = 0.5 * (t3 - 2.0 * t4 + t5);
  for (int c = 0; c < seg.count; ++c)
    theta[c] = h0 * top.theta[c] + h1 * hs * dtop.theta[c] + h2 * hs * hs * dtop.moment[c] * seg.inv_kz[c] +
               h3 * bot.theta[c] + h4 * hs * dbot.theta[c] + h5 * hs * hs * dbot.moment[c] * seg.inv_kz[c];
}

template <bool kShape, bool kSens>
void integrate(const SegmentTable& table, int n, const double* psi, TipSolution& out,
               ShapeRecorder* recorder, bool stability) {
  PassState st;
  Transform G;  // g(s)^-1 g(s_max)
  const std::vector<Segment>& segs = table.segments();
  const int tip_tube = table.tip_tube();

  TorsionState y, k1, k2, k3, k4, tmp;
  TorsionSensitivity sy, sk1, sk2, sk3, sk4, stmp;
  const int columns = kSens ? n : 0;

  // A tube not yet reached has theta = psi at its distal end: that is also the
  // value a recorder must see at a boundary where the tube ends.
  for (int i = 0; i < n; ++i) {
    st.theta[i] = psi[i];
    st.moment[i] = 0.0;
    // Every output is defined even for a tube no segment holds (validation
    // keeps sections longer than the break tolerance, so this is a safety net).
    out.proximal[i] = psi[i];
    if constexpr (kSens)
      for (int col = 0; col < n; ++col) out.dproximal[i][col] = col == i ? 1.0 : 0.0;
  }
  if (kShape && recorder != nullptr) recorder->record(table.s_max(), G, st.theta);
  out.stability = 1.0;
  out.stability_s = table.s_max();
  auto note = [&](double det, double s) {
    if (det < out.stability || !std::isfinite(det)) {
      out.stability = std::isfinite(det) ? det : -1.0;
      out.stability_s = s;
    }
  };

  for (size_t k = segs.size(); k-- > 0;) {
    const Segment& seg = segs[k];
    const int m = seg.count;
    // Tubes whose distal end is here start with theta = psi, zero moment.
    for (int c = 0; c < m; ++c) {
      const int i = seg.tube[c];
      if (seg.distal_ends & (1u << i)) {
        st.theta[i] = psi[i];
        st.moment[i] = 0.0;
        if constexpr (kSens) {
          for (int col = 0; col < n; ++col) {
            st.dtheta[i][col] = col == i ? 1.0 : 0.0;
            st.dmoment[i][col] = 0.0;
          }
        }
      }
      y.theta[c] = st.theta[i];
      y.moment[c] = st.moment[i];
      if constexpr (kSens) {
        for (int col = 0; col < n; ++col) {
          sy.theta[c][col] = st.dtheta[i][col];
          sy.moment[c][col] = st.dmoment[i][col];
        }
      }
    }
    const double len = seg.s1 - seg.s0;
    // A recorder that wants nodes inside a coupled segment gets the backbone after
    // each integration step of length h but the last (the boundary records that).
    [[maybe_unused]] auto record_step = [&](int step, double h) {
      if (recorder == nullptr || step + 1 >= seg.steps || !(recorder->node_spacing() > 0.0)) return;
      double theta_now[kMaxTubes];
      for (int i = 0; i < n; ++i) theta_now[i] = st.theta[i];
      for (int c = 0; c < m; ++c) theta_now[seg.tube[c]] = y.theta[c];
      recorder->record(seg.s1 - (step + 1) * h, G, theta_now);
    };

    if (seg.steps == 0) {
      // No torsional coupling: moments are constant, angles linear in s.
      if constexpr (kSens)
        if (stability)
          for (int q = 1; q <= kStabilitySamples; ++q) {
            const double t = len * q / kStabilitySamples;
            note(jacobi_det(out, seg, sy, n, t), seg.s1 - t);
          }
      if (kShape && seg.bending) {
        int cc = 0;
        if (seg.curved >= 0)
          while (seg.tube[cc] != seg.curved) ++cc;
        // G at distance l below the segment's top: a helix (one curved tube) or a
        // translation along z (straight).
        auto below_top = [&](double l, const Transform& top) {
          if (seg.curved < 0) {
            Transform t;
            t.p = Vec3(0.0, 0.0, l);
            return t * top;
          }
          const double tau = y.moment[cc] * seg.inv_kz[cc];
          const double theta_b = y.theta[cc];
          return helix_segment(seg.kk_over_K[cc], tau, theta_b - tau * l, theta_b, l) * top;
        };
        const double spacing = recorder != nullptr ? recorder->node_spacing() : 0.0;
        if (spacing > 0.0) {
          // Nodes every len / pieces: in the curved tube's material frame each piece
          // is the same exp(step xi), so G(l) = Rz(theta(l)) exp(step xi)^k Rz(-theta_b) G.
          const int pieces = static_cast<int>(std::ceil(len / spacing));
          const double step = len / pieces;
          double theta_now[kMaxTubes];
          for (int i = 0; i < n; ++i) theta_now[i] = st.theta[i];
          const double kappa = seg.curved >= 0 ? seg.kk_over_K[cc] : 0.0;
          const double tau = seg.curved >= 0 ? y.moment[cc] * seg.inv_kz[cc] : 0.0;
          const double theta_b = seg.curved >= 0 ? y.theta[cc] : 0.0;
          const Transform E = exp_se3(Vec3(0.0, kappa * step, tau * step), Vec3(0.0, 0.0, step));
          const Transform T = rot_z_transform(-theta_b) * G;
          Transform M = E;
          for (int q = 1; q < pieces; ++q, M = M * E) {
            const double l = step * q;
            for (int c = 0; c < m; ++c) theta_now[seg.tube[c]] = y.theta[c] - y.moment[c] * seg.inv_kz[c] * l;
            double sn, cs;
            fast_sincos(theta_b - tau * l, sn, cs);
            Transform R;
            R.R << cs, -sn, 0.0, sn, cs, 0.0, 0.0, 0.0, 1.0;
            recorder->record(seg.s1 - l, R * (M * T), theta_now);
          }
        }
        G = below_top(len, G);
      }
      for (int c = 0; c < m; ++c) {
        y.theta[c] -= y.moment[c] * seg.inv_kz[c] * len;
        if constexpr (kSens)
          for (int col = 0; col < columns; ++col)
            sy.theta[c][col] -= sy.moment[c][col] * seg.inv_kz[c] * len;
      }
    } else if (seg.order == 6) {
      const double h = len / seg.steps;
      const double hs = -h;  // stepping toward smaller s
      TorsionState k[kRK6Stages], top, dtop;
      TorsionSensitivity sk[kRK6Stages], snew;
      double scratch[2];
      torsion_rhs<kSens>(seg, y, k[0], scratch, columns, &sy, &sk[0]);
      for (int step = 0; step < seg.steps; ++step) {
        for (int i = 1; i < kRK6Stages; ++i) {
          rk_point<kSens>(m, columns, y, sy, hs, kRK6A[i], i, k, sk, tmp, stmp);
          torsion_rhs<kSens>(seg, tmp, k[i], scratch, columns, &stmp, &sk[i]);
        }
        if constexpr (kShape) {
          top = y;
          dtop = k[0];
        }
        rk_point<kSens>(m, columns, y, sy, hs, kRK6B, kRK6Stages, k, sk, tmp, snew);
        y = tmp;
        if constexpr (kSens) sy = snew;
        if constexpr (kSens)
          if (stability) note(jacobi_det(out, seg, sy, n, 0.0), seg.s1 - (step + 1) * h);
        torsion_rhs<kSens>(seg, y, k[0], scratch, columns, &sy, &sk[0]);
        if constexpr (kShape) {
          // Nodes in the direction of the step (g' = g xi from the bottom up): the
          // first is nearest the bottom, t = 1 - node from the top.
          double u[3][2], theta_node[kMaxTubes];
          for (int q = 0; q < 3; ++q) {
            hermite_angles(seg, hs, 1.0 - kGauss3Node[q], top, dtop, y, k[0], theta_node);
            bending_curvature(seg, theta_node, u[q]);
          }
          Vec3 w, v;
          magnus6_twist(u[0], u[1], u[2], h, w, v);
          G = exp_se3(w, v) * G;
          record_step(step, h);
        }
      }
    } else {
      const double h = len / seg.steps;
      const double hs = -h;  // stepping toward smaller s
      double u_top[2], u_bot[2], u_mid[2];
      torsion_rhs<kSens>(seg, y, k1, u_top, columns, &sy, &sk1);
      for (int step = 0; step < seg.steps; ++step) {
        for (int c = 0; c < m; ++c) {
          tmp.theta[c] = y.theta[c] + 0.5 * hs * k1.theta[c];
          tmp.moment[c] = y.moment[c] + 0.5 * hs * k1.moment[c];
          if constexpr (kSens)
            for (int col = 0; col < columns; ++col) {
              stmp.theta[c][col] = sy.theta[c][col] + 0.5 * hs * sk1.theta[c][col];
              stmp.moment[c][col] = sy.moment[c][col] + 0.5 * hs * sk1.moment[c][col];
            }
        }
        double scratch[2];
        torsion_rhs<kSens>(seg, tmp, k2, scratch, columns, &stmp, &sk2);
        for (int c = 0; c < m; ++c) {
          tmp.theta[c] = y.theta[c] + 0.5 * hs * k2.theta[c];
          tmp.moment[c] = y.moment[c] + 0.5 * hs * k2.moment[c];
          if constexpr (kSens)
            for (int col = 0; col < columns; ++col) {
              stmp.theta[c][col] = sy.theta[c][col] + 0.5 * hs * sk2.theta[c][col];
              stmp.moment[c][col] = sy.moment[c][col] + 0.5 * hs * sk2.moment[c][col];
            }
        }
        torsion_rhs<kSens>(seg, tmp, k3, scratch, columns, &stmp, &sk3);
        for (int c = 0; c < m; ++c) {
          tmp.theta[c] = y.theta[c] + hs * k3.theta[c];
          tmp.moment[c] = y.moment[c] + hs * k3.moment[c];
          if constexpr (kSens)
            for (int col = 0; col < columns; ++col) {
              stmp.theta[c][col] = sy.theta[c][col] + hs * sk3.theta[c][col];
              stmp.moment[c][col] = sy.moment[c][col] + hs * sk3.moment[c][col];
            }
        }
        torsion_rhs<kSens>(seg, tmp, k4, scratch, columns, &stmp, &sk4);
        const double w = hs / 6.0;
        double theta_top[kMaxTubes], dtheta_top[kMaxTubes];
        for (int c = 0; c < m; ++c) {
          theta_top[c] = y.theta[c];
          dtheta_top[c] = k1.theta[c];
          y.theta[c] += w * (k1.theta[c] + 2.0 * (k2.theta[c] + k3.theta[c]) + k4.theta[c]);
          y.moment[c] += w * (k1.moment[c] + 2.0 * (k2.moment[c] + k3.moment[c]) + k4.moment[c]);
          if constexpr (kSens)
            for (int col = 0; col < columns; ++col) {
              sy.theta[c][col] += w * (sk1.theta[c][col] + 2.0 * (sk2.theta[c][col] +
                                                                  sk3.theta[c][col]) +
                                       sk4.theta[c][col]);
              sy.moment[c][col] += w * (sk1.moment[c][col] + 2.0 * (sk2.moment[c][col] +
                                                                    sk3.moment[c][col]) +
                                        sk4.moment[c][col]);
            }
        }
        if constexpr (kSens)
          if (stability) note(jacobi_det(out, seg, sy, n, 0.0), seg.s1 - (step + 1) * h);
        // Derivative at the new point: next step's first stage, and the lower node.
        torsion_rhs<kSens>(seg, y, k1, u_bot, columns, &sy, &sk1);
        if constexpr (kShape) {
          double theta_mid[kMaxTubes];
          for (int c = 0; c < m; ++c)
            theta_mid[c] = 0.5 * (y.theta[c] + theta_top[c]) +
                           0.125 * h * (k1.theta[c] - dtheta_top[c]);
          bending_curvature(seg, theta_mid, u_mid);
          G = magnus_step(u_bot, u_mid, u_top, h) * G;
          u_top[0] = u_bot[0];
          u_top[1] = u_bot[1];
          record_step(step, h);
        }
      }
    }

    for (int c = 0; c < m; ++c) {
      const int i = seg.tube[c];
      st.theta[i] = y.theta[c];
      st.moment[i] = y.moment[c];
      if constexpr (kSens)
        for (int col = 0; col < n; ++col) {
          st.dtheta[i][col] = sy.theta[c][col];
          st.dmoment[i][col] = sy.moment[c][col];
        }
      if (seg.proximal_ends & (1u << i)) {
        out.proximal[i] = y.theta[c];
        if constexpr (kSens)
          for (int col = 0; col < n; ++col) out.dproximal[i][col] = sy.theta[c][col];
      }
    }
    if (kShape && recorder != nullptr && seg.bending) recorder->record(seg.s0, G, st.theta);
  }

  for (int i = 0; i < n; ++i) out.alpha[i] = out.proximal[i] - out.proximal[0];
  if constexpr (kShape) {
    out.bishop_tip = G;
    out.tip = rot_z_transform(-out.proximal[0]) * G * rot_z_transform(psi[tip_tube]);
  }
}

}  // namespace

double TipSolver::convexity_measure() const {
  if (!built_) throw std::logic_error("TipSolver::convexity_measure called before set_offsets");
  const int n = robot_->num_tubes();
  const std::vector<Segment>& segs = table_.segments();
  // X (theta rows) and its moment rows, per tube, columns = the tubes' distal angles.
  double xt[kMaxTubes][kMaxTubes], xm[kMaxTubes][kMaxTubes];
  TipSolution frozen;  // dproximal: the rows of the tubes already passed
  for (int i = 0; i < n; ++i)
    for (int col = 0; col < n; ++col) {
      xt[i][col] = frozen.dproximal[i][col] = col == i ? 1.0 : 0.0;
      xm[i][col] = 0.0;
    }
  double worst = 1.0;
  auto note = [&](double det) { worst = std::isfinite(det) ? std::min(worst, det) : -1.0; };
  TorsionSensitivity sy, k1, k2, k3, k4, tmp;
  for (size_t k = segs.size(); k-- > 0;) {
    const Segment& seg = segs[k];
    const int m = seg.count;
    for (int c = 0; c < m; ++c) {
      const int i = seg.tube[c];
      if (seg.distal_ends & (1u << i))
        for (int col = 0; col < n; ++col) {
          xt[i][col] = col == i ? 1.0 : 0.0;
          xm[i][col] = 0.0;
        }
      for (int col = 0; col < n; ++col) {
        sy.theta[c][col] = xt[i][col];
        sy.moment[c][col] = xm[i][col];
      }
    }
    const double len = seg.s1 - seg.s0;
    if (seg.steps == 0) {
      // No coupling: the moments are constant and det X a polynomial in s.
      for (int q = 1; q <= kStabilitySamples; ++q)
        note(jacobi_det(frozen, seg, sy, n, len * q / kStabilitySamples));
      for (int c = 0; c < m; ++c)
        for (int col = 0; col < n; ++col) sy.theta[c][col] -= sy.moment[c][col] * seg.inv_kz[c] * len;
    } else {
      // d(moment)/ds = A X with A = -sum over pairs |c_ij| (e_i - e_j)(e_i - e_j)^T,
      // c_ij = kk_i kk_j / K: the lower bound of the coupling energy's Hessian
      // c_ij cos(theta_i - theta_j) (e_i - e_j)(e_i - e_j)^T.
      double a[kMaxTubes][kMaxTubes];
      for (int c = 0; c < m; ++c) {
        a[c][c] = 0.0;
        for (int d = 0; d < m; ++d)
          if (d != c) {
            a[c][d] = std::fabs(seg.kk[c] * seg.kk_over_K[d]);
            a[c][c] -= a[c][d];
          }
      }
      auto rhs = [&](const TorsionSensitivity& x, TorsionSensitivity& dx) {
        for (int c = 0; c < m; ++c)
          for (int col = 0; col < n; ++col) {
            double sum = 0.0;
            for (int d = 0; d < m; ++d) sum += a[c][d] * x.theta[d][col];
            dx.theta[c][col] = x.moment[c][col] * seg.inv_kz[c];
            dx.moment[c][col] = sum;
          }
      };
      // RK4 here: a sixth-order segment's long steps are cut in four, so that the
      // certificate's error stays that of the fourth-order steps it was sized for.
      const int steps = seg.order == 6 ? 4 * seg.steps : seg.steps;
      const double hs = -len / steps;  // toward smaller s
      auto stage = [&](const TorsionSensitivity& d, double f) {
        for (int c = 0; c < m; ++c)
          for (int col = 0; col < n; ++col) {
            tmp.theta[c][col] = sy.theta[c][col] + f * hs * d.theta[c][col];
            tmp.moment[c][col] = sy.moment[c][col] + f * hs * d.moment[c][col];
          }
      };
      for (int step = 0; step < steps; ++step) {
        rhs(sy, k1);
        stage(k1, 0.5);
        rhs(tmp, k2);
        stage(k2, 0.5);
        rhs(tmp, k3);
        stage(k3, 1.0);
        rhs(tmp, k4);
        const double w = hs / 6.0;
        for (int c = 0; c < m; ++c)
          for (int col = 0; col < n; ++col) {
            sy.theta[c][col] += w * (k1.theta[c][col] + 2.0 * (k2.theta[c][col] + k3.theta[c][col]) + k4.theta[c][col]);
            sy.moment[c][col] += w * (k1.moment[c][col] + 2.0 * (k2.moment[c][col] + k3.moment[c][col]) + k4.moment[c][col]);
          }
        note(jacobi_det(frozen, seg, sy, n, 0.0));
      }
    }
    for (int c = 0; c < m; ++c) {
      const int i = seg.tube[c];
      for (int col = 0; col < n; ++col) {
        xt[i][col] = sy.theta[c][col];
        xm[i][col] = sy.moment[c][col];
        if (seg.proximal_ends & (1u << i)) frozen.dproximal[i][col] = sy.theta[c][col];
      }
    }
  }
  return worst;
}

bool TipSolver::has_unique_solution() const {
  if (!built_) throw std::logic_error("TipSolver::has_unique_solution called before set_offsets");
  // With eta the angle variations (eta_i = 0 at tube i's proximal end d_i), the
  // worst-case second variation is Q = sum_i int k_z,i eta_i'^2 - sum_{i<j} int
  // |c_ij| (eta_i - eta_j)^2. Using (a - b)^2 <= 2 (a^2 + b^2) and eta_i(s)^2 <=
  // (s - d_i) int eta_i'^2, Q >= sum_i (min k_z,i - 2 int sum_j |c_ij| (s - d_i) ds)
  // int eta_i'^2: positive when every bracket is. For two equal tubes on one
  // overlap this asks lambda < 1.41 (the exact limit is pi / 2).
  const int n = robot_->num_tubes();
  double stiffness[kMaxTubes], coupling[kMaxTubes];
  for (int i = 0; i < n; ++i) {
    stiffness[i] = std::numeric_limits<double>::infinity();
    coupling[i] = 0.0;
  }
  for (const Segment& seg : table_.segments()) {
    for (int c = 0; c < seg.count; ++c) {
      const int i = seg.tube[c];
      stiffness[i] = std::min(stiffness[i], 1.0 / seg.inv_kz[c]);
      if (seg.steps == 0) continue;  // no coupling here
      double sum = 0.0;
      for (int d = 0; d < seg.count; ++d)
        if (d != c) sum += std::fabs(seg.kk[c] * seg.kk_over_K[d]);
      const double a = seg.s0 - offset_[i], b = seg.s1 - offset_[i];
      coupling[i] += sum * (b * b - a * a);  // 2 * sum * int (s - d_i) ds
    }
  }
  bool bound = true;
  for (int i = 0; i < n && bound; ++i) bound = coupling[i] < stiffness[i];
  return bound || convexity_measure() > 1e-3;
}

TipSolver::TipSolver(const Robot& robot, IntegrationSettings settings)
    : robot_(&robot), settings_(settings), table_(robot) {
  for (double& d : offset_) d = 0.0;
}

void TipSolver::set_offsets(const double* offset) {
  const int n = robot_->num_tubes();
  bool same = built_ && !has_extra_breaks_;
  for (int i = 0; i < n && same; ++i) same = offset_[i] == offset[i];
  if (same) return;
  for (int i = 0; i < n; ++i) offset_[i] = offset[i];
  table_.build(offset_, settings_);
  built_ = true;
  has_extra_breaks_ = false;
}

void TipSolver::set_free_translations(const double* values) {
  double offset[kMaxTubes];
  robot_->reduced_offsets(values, offset);
  set_offsets(offset);
}

void TipSolver::set_offsets_with_breaks(const double* offset, const double* breaks,
                                        int num_breaks) {
  const int n = robot_->num_tubes();
  for (int i = 0; i < n; ++i) offset_[i] = offset[i];
  table_.build(offset_, settings_, breaks, num_breaks);
  built_ = true;
  has_extra_breaks_ = true;
}

void TipSolver::solve(const double* psi, unsigned outputs, TipSolution& out,
                      ShapeRecorder* recorder) const {
  if (!built_) throw std::logic_error("TipSolver::solve called before set_offsets");
  const int n = robot_->num_tubes();
  // Only differences of psi matter; subtracting psi_1 keeps the angles small.
  double rel[kMaxTubes];
  for (int i = 0; i < n; ++i) rel[i] = psi[i] - psi[0];
  const bool stability = outputs & kTipStability;
  const bool shape = outputs & kTipShape, sens = stability || (outputs & kTipSensitivity);
  if (shape && sens)
    integrate<true, true>(table_, n, rel, out, recorder, stability);
  else if (shape)
    integrate<true, false>(table_, n, rel, out, recorder, false);
  else if (sens)
    integrate<false, true>(table_, n, rel, out, recorder, stability);
  else
    integrate<false, false>(table_, n, rel, out, recorder, false);
  for (int i = 0; i < n; ++i) out.proximal[i] += psi[0];
}

}  // namespace ctrkit
