// The lockstep tip pass (detail/tip_lanes.hpp): the fourth-order pass of
// tip_ivp.cpp (the shape, the variations, the Jacobi measure), written once for a
// vector of kTipLanes doubles (GCC / Clang vector extensions), operation for
// operation, so that each lane computes what the one-configuration pass computes.
// The pass is compiled for AVX-512 (x86-64-v4), AVX2 + FMA (x86-64-v3) and the
// baseline, and the best the CPU has runs (a build that targets AVX-512 already
// compiles it once); so results agree with the scalar pass to rounding, not bit
// for bit, but each configuration's result never depends on the other lanes or the
// thread count.
#include "detail/tip_lanes.hpp"

#include "detail/cpu_levels.hpp"

#include "ctrkit/tip_ivp.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace ctrkit::detail {

bool lanes_support(const SegmentTable& table) {
  for (const Segment& seg : table.segments())
    if (seg.steps > 0 && seg.order != 4) return false;
  return true;
}

TipLaneBatch::TipLaneBatch(const Robot& robot, const IntegrationSettings& settings, unsigned outputs,
                           TipRowSink& sink)
    : robot_(robot), settings_(settings), outputs_(outputs), sink_(sink), fallback_(robot, settings) {
  tables_.reserve(kTables);
}

// A table no lane and no next row can use (made on first need: a short batch makes
// one or two).
int TipLaneBatch::free_table() {
  const int made = static_cast<int>(tables_.size());
  for (int t = 0; t < made; ++t)
    if (refs_[t] == 0 && t != last_) return t;
  tables_.emplace_back(robot_);  // made < kTables: at most kTables - 1 are in use
  return made;
}

void TipLaneBatch::add(long row, const double* offset, const double* psi) {
  const int n = robot_.num_tubes();
  bool same = last_ >= 0;
  for (int i = 0; i < n && same; ++i) same = last_offset_[i] == offset[i];
  if (!same) {
    const int t = free_table();
    tables_[static_cast<std::size_t>(t)].build(offset, settings_);
    last_ = t;
    last_in_lanes_ = lanes_support(tables_[static_cast<std::size_t>(t)]);
    for (int i = 0; i < n; ++i) last_offset_[i] = offset[i];
  }
  const SegmentTable& table = tables_[static_cast<std::size_t>(last_)];
  if (!last_in_lanes_) {
    fallback_.set_offsets(offset);
    fallback_.solve(psi, outputs_, sol_);
    sink_.row(row, sol_);
    return;
  }
  Group* group = nullptr;
  for (Group& g : groups_)
    if (g.lanes > 0 && same_lane_structure(tables_[static_cast<std::size_t>(g.table[0])], table)) {
      group = &g;
      break;
    }
  if (group == nullptr) {
    for (Group& g : groups_)
      if (g.lanes == 0) group = &g;
    if (group == nullptr) {
      // Every group holds another structure: the fullest goes now.
      group = &groups_[0];
      for (Group& g : groups_)
        if (g.lanes > group->lanes) group = &g;
      run(*group);
    }
  }
  const int l = group->lanes++;
  group->table[l] = last_;
  ++refs_[last_];
  group->row[l] = row;
  for (int i = 0; i < n; ++i) group->psi[l][i] = psi[i];
  if (group->lanes == kTipLanes) run(*group);
}

void TipLaneBatch::finish() {
  for (Group& g : groups_)
    if (g.lanes > 0) run(g);
}

void TipLaneBatch::run(Group& g) {
  TipLanesInput in;
  in.lanes = g.lanes;
  for (int l = 0; l < g.lanes; ++l) {
    in.table[l] = &tables_[static_cast<std::size_t>(g.table[l])];
    in.psi[l] = g.psi[l];
  }
  const int n = robot_.num_tubes();
  solve_tip_lanes(in, n, outputs_, result_);
  const bool variations = outputs_ & (kTipSensitivity | kTipStability);
  for (int l = 0; l < g.lanes; ++l) {
    for (int i = 0; i < n; ++i) {
      sol_.proximal[i] = result_.proximal[l][i];
      sol_.alpha[i] = result_.proximal[l][i] - result_.proximal[l][0];
      if (variations)
        for (int col = 0; col < n; ++col) sol_.dproximal[i][col] = result_.dproximal[l][i][col];
    }
    if (outputs_ & kTipShape) sol_.tip = result_.tip[l];
    sol_.stability = result_.stability[l];
    sol_.stability_s = result_.stability_s[l];
    sink_.row(g.row[l], sol_);
    --refs_[g.table[l]];
  }
  g.lanes = 0;
}

bool same_lane_structure(const SegmentTable& a, const SegmentTable& b) {
  if (&a == &b) return true;
  const std::vector<Segment>& x = a.segments();
  const std::vector<Segment>& y = b.segments();
  if (x.size() != y.size() || a.tip_tube() != b.tip_tube()) return false;
  for (size_t k = 0; k < x.size(); ++k) {
    const Segment& s = x[k];
    const Segment& t = y[k];
    if (s.count != t.count || s.bending != t.bending || (s.steps == 0) != (t.steps == 0) ||
        s.order != t.order || s.curved != t.curved || s.distal_ends != t.distal_ends ||
        s.proximal_ends != t.proximal_ends)
      return false;
    // The same sections give the same stiffness and precurvature parameters.
    for (int c = 0; c < s.count; ++c)
      if (s.tube[c] != t.tube[c] || s.section[c] != t.section[c]) return false;
  }
  return true;
}

}  // namespace ctrkit::detail

#if defined(__GNUC__)

#pragma GCC diagnostic ignored "-Wpsabi"  // the vector helpers are always inlined

namespace ctrkit::detail {
namespace {

constexpr int W = kTipLanes;
using vd = double __attribute__((vector_size(8 * W)));
using vl = long long __attribute__((vector_size(8 * W)));

#define CTRKIT_LANE inline __attribute__((always_inline))

// The pass is compiled three times, each variant inlining every helper for its
// target: AVX-512 (x86-64-v4), AVX2 + FMA (x86-64-v3) and the baseline, and the
// first the CPU runs is called (kernel_index(), decided once; detail/cpu_levels.hpp).
// The baseline is for CPUs older than AVX2 only: it is built at -O1, which spares
// half of the file's build time; the same operations in the same order give it the
// same results.
#if CTRKIT_X86_LEVELS
#define CTRKIT_LANE_VARIANTS 1
#define CTRKIT_LANE_V4 CTRKIT_TARGET_X86_64_V4
#define CTRKIT_LANE_V3 CTRKIT_TARGET_X86_64_V3
#define CTRKIT_LANE_BASELINE __attribute__((optimize("O1")))
#else
#define CTRKIT_LANE_VARIANTS 0
#endif

CTRKIT_LANE vd splat(double a) { return vd{} + a; }
CTRKIT_LANE vd pick(vl m, vd a, vd b) { return m ? a : b; }

// fast_math.hpp's sincos, lane by lane (the same reduction and polynomials).
CTRKIT_LANE void lane_sincos(vd x, vd& s, vd& c) {
  vd sr, cr, shifted;
  sincos_reduced(x, sr, cr, shifted);
  const vl bits = (vl)shifted;  // a bit cast between vector types
  const vl q = bits & 3;
  const vl odd = (q & 1) != 0;
  const vd a = pick(odd, cr, sr), b = pick(odd, sr, cr);
  s = pick((q & 2) != 0, -a, a);
  c = pick(((q + 1) & 2) != 0, -b, b);
  // Large or non-finite arguments: the library, as the scalar version does.
  const vd ax = (vd)((vl)x & 0x7fffffffffffffffLL);
  const vl bad = !(ax < 1e5);
  bool any = false;
  for (int l = 0; l < W; ++l) any |= bad[l] != 0;
  if (any)
    for (int l = 0; l < W; ++l)
      if (bad[l]) {
        s[l] = std::sin(x[l]);
        c[l] = std::cos(x[l]);
      }
}

CTRKIT_LANE vd lane_sqrt(vd x) {
  vd r;
  for (int l = 0; l < W; ++l) r[l] = std::sqrt(x[l]);
  return r;
}

struct LaneTransform {
  vd R[3][3];
  vd p[3];
};

CTRKIT_LANE void identity(LaneTransform& t) {
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) t.R[a][b] = splat(a == b ? 1.0 : 0.0);
    t.p[a] = splat(0.0);
  }
}

// A * B, with the sums in the order of Eigen's 3 x 3 products.
CTRKIT_LANE void compose(const LaneTransform& A, const LaneTransform& B, LaneTransform& out) {
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) out.R[a][b] = A.R[a][0] * B.R[0][b] + A.R[a][1] * B.R[1][b] + A.R[a][2] * B.R[2][b];
    out.p[a] = A.R[a][0] * B.p[0] + A.R[a][1] * B.p[1] + A.R[a][2] * B.p[2] + A.p[a];
  }
}

CTRKIT_LANE void pick(vl m, const LaneTransform& a, LaneTransform& b) {
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) b.R[r][k] = pick(m, a.R[r][k], b.R[r][k]);
    b.p[r] = pick(m, a.p[r], b.p[r]);
  }
}

// lie_group.hpp's exp_se3: both branches computed, the lane's one kept.
CTRKIT_LANE void lane_exp_se3(const vd w[3], const vd v[3], LaneTransform& g) {
  const vd t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
  const vl small = t2 < 1e-2;
  const vd as = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)));
  const vd bs = 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0)));
  const vd cs = 1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0 * (1.0 - t2 / 110.0)));
  const vd tc = pick(small, splat(1.0), t2);  // keeps the unused branch finite
  const vd t = lane_sqrt(tc);
  vd s, co;
  lane_sincos(t, s, co);
  const vd a = pick(small, as, s / t);
  const vd b = pick(small, bs, (1.0 - co) / tc);
  const vd c = pick(small, cs, (t - s) / (tc * t));
  const vd d = 1.0 - b * t2;
  const vd x = w[0], y = w[1], z = w[2];
  const vd bxy = b * x * y, bxz = b * x * z, byz = b * y * z;
  g.R[0][0] = d + b * x * x;
  g.R[0][1] = bxy - a * z;
  g.R[0][2] = bxz + a * y;
  g.R[1][0] = bxy + a * z;
  g.R[1][1] = d + b * y * y;
  g.R[1][2] = byz - a * x;
  g.R[2][0] = bxz - a * y;
  g.R[2][1] = byz + a * x;
  g.R[2][2] = d + b * z * z;
  const vd wv[3] = {y * v[2] - z * v[1], z * v[0] - x * v[2], x * v[1] - y * v[0]};
  const vd wwv[3] = {y * wv[2] - z * wv[1], z * wv[0] - x * wv[2], x * wv[1] - y * wv[0]};
  for (int k = 0; k < 3; ++k) g.p[k] = v[k] + b * wv[k] + c * wwv[k];
}

// Rz(a) * T (a given by its sine and cosine).
CTRKIT_LANE void rotate_z_left(vd sn, vd cs, LaneTransform& t) {
  for (int k = 0; k < 3; ++k) {
    const vd r0 = t.R[0][k], r1 = t.R[1][k];
    t.R[0][k] = cs * r0 - sn * r1;
    t.R[1][k] = sn * r0 + cs * r1;
  }
  const vd p0 = t.p[0], p1 = t.p[1];
  t.p[0] = cs * p0 - sn * p1;
  t.p[1] = sn * p0 + cs * p1;
}

// T * Rz(a).
CTRKIT_LANE void rotate_z_right(const LaneTransform& t, vd sn, vd cs, LaneTransform& out) {
  out = t;
  for (int r = 0; r < 3; ++r) {
    out.R[r][0] = t.R[r][0] * cs + t.R[r][1] * sn;
    out.R[r][1] = -t.R[r][0] * sn + t.R[r][1] * cs;
  }
}

// The torsion state of the tubes present (indexed like Segment::tube), and with
// kSens its variations d / d psi_k (columns k < num_tubes). Only the first `m`
// rows and `n` columns are ever touched.
template <bool kSens>
struct LaneTorsion {
  vd theta[kMaxTubes];
  vd moment[kMaxTubes];
};
template <>
struct LaneTorsion<true> {
  vd theta[kMaxTubes];
  vd moment[kMaxTubes];
  vd dtheta[kMaxTubes][kMaxTubes];
  vd dmoment[kMaxTubes][kMaxTubes];
};

// out = y + a k (the state and its variations).
template <bool kSens>
CTRKIT_LANE void lane_axpy(int m, int n, const LaneTorsion<kSens>& y, vd a, const LaneTorsion<kSens>& k,
                           LaneTorsion<kSens>& out) {
  for (int c = 0; c < m; ++c) {
    out.theta[c] = y.theta[c] + a * k.theta[c];
    out.moment[c] = y.moment[c] + a * k.moment[c];
    if constexpr (kSens)
      for (int col = 0; col < n; ++col) {
        out.dtheta[c][col] = y.dtheta[c][col] + a * k.dtheta[c][col];
        out.dmoment[c][col] = y.dmoment[c][col] + a * k.dmoment[c][col];
      }
  }
}

// The RK4 update y + w6 (k1 + 2 (k2 + k3) + k4).
template <bool kSens>
CTRKIT_LANE void lane_rk4(int m, int n, const LaneTorsion<kSens>& y, vd w6, const LaneTorsion<kSens>& k1,
                          const LaneTorsion<kSens>& k2, const LaneTorsion<kSens>& k3, const LaneTorsion<kSens>& k4,
                          LaneTorsion<kSens>& out) {
  for (int c = 0; c < m; ++c) {
    out.theta[c] = y.theta[c] + w6 * (k1.theta[c] + 2.0 * (k2.theta[c] + k3.theta[c]) + k4.theta[c]);
    out.moment[c] = y.moment[c] + w6 * (k1.moment[c] + 2.0 * (k2.moment[c] + k3.moment[c]) + k4.moment[c]);
    if constexpr (kSens)
      for (int col = 0; col < n; ++col) {
        out.dtheta[c][col] = y.dtheta[c][col] + w6 * (k1.dtheta[c][col] + 2.0 * (k2.dtheta[c][col] +
                                                                              k3.dtheta[c][col]) +
                                                   k4.dtheta[c][col]);
        out.dmoment[c][col] = y.dmoment[c][col] + w6 * (k1.dmoment[c][col] + 2.0 * (k2.dmoment[c][col] +
                                                                                k3.dmoment[c][col]) +
                                                     k4.dmoment[c][col]);
      }
  }
}

// to = mask ? from : to (all lanes when `mask` is null). The lane helpers are
// functions that are always inlined, never lambdas: a lambda is compiled for the
// baseline, and a vector passed to it from an AVX clone would arrive garbled.
CTRKIT_LANE void lane_take(const vl* mask, vd from, vd& to) { to = mask != nullptr ? pick(*mask, from, to) : from; }

// to = mask ? from : to, row by row (all lanes when `mask` is null).
template <bool kSens>
CTRKIT_LANE void lane_take(int m, int n, const vl* mask, const LaneTorsion<kSens>& from, LaneTorsion<kSens>& to) {
  for (int c = 0; c < m; ++c) {
    lane_take(mask, from.theta[c], to.theta[c]);
    lane_take(mask, from.moment[c], to.moment[c]);
    if constexpr (kSens)
      for (int col = 0; col < n; ++col) {
        lane_take(mask, from.dtheta[c][col], to.dtheta[c][col]);
        lane_take(mask, from.dmoment[c][col], to.dmoment[c][col]);
      }
  }
}

// torsion_rhs lane by lane (with kSens its variational equations for n columns).
template <bool kSens>
CTRKIT_LANE void lane_rhs(const Segment& seg, int n, const LaneTorsion<kSens>& y, LaneTorsion<kSens>& dy, vd ub[2]) {
  vd sn[kMaxTubes], cs[kMaxTubes];
  vd ubx = splat(0.0), uby = splat(0.0);
  for (int c = 0; c < seg.count; ++c) {
    lane_sincos(y.theta[c], sn[c], cs[c]);
    ubx -= seg.kk_over_K[c] * sn[c];
    uby += seg.kk_over_K[c] * cs[c];
  }
  ub[0] = ubx;
  ub[1] = uby;
  for (int c = 0; c < seg.count; ++c) {
    dy.theta[c] = y.moment[c] * seg.inv_kz[c];
    dy.moment[c] = seg.kk[c] * (cs[c] * ubx + sn[c] * uby);
  }
  if constexpr (kSens) {
    vd uiy[kMaxTubes];
    for (int c = 0; c < seg.count; ++c) uiy[c] = cs[c] * uby - sn[c] * ubx;
    for (int k = 0; k < n; ++k) {
      vd sum_c = splat(0.0), sum_s = splat(0.0);
      for (int j = 0; j < seg.count; ++j) {
        sum_c += seg.kk_over_K[j] * cs[j] * y.dtheta[j][k];
        sum_s += seg.kk_over_K[j] * sn[j] * y.dtheta[j][k];
      }
      for (int c = 0; c < seg.count; ++c) {
        dy.dtheta[c][k] = y.dmoment[c][k] * seg.inv_kz[c];
        dy.dmoment[c][k] = seg.kk[c] * (uiy[c] * y.dtheta[c][k] - (cs[c] * sum_c + sn[c] * sum_s));
      }
    }
  }
}

CTRKIT_LANE void lane_curvature(const Segment& seg, const vd* theta, vd ub[2]) {
  vd ubx = splat(0.0), uby = splat(0.0);
  for (int c = 0; c < seg.count; ++c) {
    vd sn, cs;
    lane_sincos(theta[c], sn, cs);
    ubx -= seg.kk_over_K[c] * sn;
    uby += seg.kk_over_K[c] * cs;
  }
  ub[0] = ubx;
  ub[1] = uby;
}

// magnus_step(ua, um, ub, h) * G.
CTRKIT_LANE void lane_magnus_step(const vd ua[2], const vd um[2], const vd ub[2], vd h, const LaneTransform& G,
                                  LaneTransform& out) {
  const vd w6 = h / 6.0, c12 = h * h / 12.0;
  const vd w[3] = {w6 * (ua[0] + 4.0 * um[0] + ub[0]), w6 * (ua[1] + 4.0 * um[1] + ub[1]),
                   c12 * (ua[0] * ub[1] - ua[1] * ub[0])};
  const vd v[3] = {c12 * (ua[1] - ub[1]), -c12 * (ua[0] - ub[0]), h};
  LaneTransform g;
  lane_exp_se3(w, v, g);
  compose(g, G, out);
}

// small_determinant lane by lane: the same partial pivoting (the first largest
// |entry|), row swaps by selection.
CTRKIT_LANE vd lane_determinant(vd (*a)[kMaxTubes], int n) {
  vd det = splat(1.0);
  vl zero = splat(0.0) != splat(0.0);  // no lane yet
  for (int k = 0; k < n; ++k) {
    vd best = a[k][k], p = splat(k);
    vd best_abs = (vd)((vl)best & 0x7fffffffffffffffLL);
    for (int i = k + 1; i < n; ++i) {
      const vd v = (vd)((vl)a[i][k] & 0x7fffffffffffffffLL);
      const vl bigger = v > best_abs;
      best_abs = pick(bigger, v, best_abs);
      p = pick(bigger, splat(i), p);
    }
    zero |= best_abs == 0.0;
    for (int i = k + 1; i < n; ++i) {
      const vl swap = p == static_cast<double>(i);
      for (int j = k; j < n; ++j) {
        const vd t = a[k][j];
        a[k][j] = pick(swap, a[i][j], t);
        a[i][j] = pick(swap, t, a[i][j]);
      }
    }
    det = pick(p != static_cast<double>(k), -det, det);
    det *= a[k][k];
    const vd inv = 1.0 / pick(zero, splat(1.0), a[k][k]);  // lanes already at 0 stay finite
    for (int i = k + 1; i < n; ++i) {
      const vd f = a[i][k] * inv;
      for (int j = k + 1; j < n; ++j) a[i][j] -= f * a[k][j];
    }
  }
  return pick(zero, splat(0.0), det);
}

// The Jacobi determinant at one point (tip_ivp.cpp's jacobi_det): the frozen rows
// of the tubes already passed, the present tubes' rows moved by t along their rate;
// a lower (or non-finite) value is noted with its arc length s, in the lanes of `mask`.
template <bool kSens>
CTRKIT_LANE void lane_note(const Segment& seg, int n, const LaneTorsion<kSens>& frozen, const LaneTorsion<kSens>& z,
                           vd t, vd s, const vl* mask, vd& stability, vd& stability_s) {
  if constexpr (kSens) {
    vd X[kMaxTubes][kMaxTubes];
    for (int i = 0; i < n; ++i)
      for (int col = 0; col < n; ++col) X[i][col] = frozen.dtheta[i][col];
    for (int c = 0; c < seg.count; ++c)
      for (int col = 0; col < n; ++col) X[seg.tube[c]][col] = z.dtheta[c][col] - t * z.dmoment[c][col] * seg.inv_kz[c];
    const vd det = lane_determinant(X, n);
    const vl finite = det - det == 0.0;
    vl lower = (det < stability) | ~finite;
    if (mask != nullptr) lower &= *mask;
    stability = pick(lower, pick(finite, det, splat(-1.0)), stability);
    stability_s = pick(lower, s, stability_s);
  }
}

template <bool kShape, bool kSens, bool kStab>
CTRKIT_LANE void lockstep_pass(const TipLanesInput& in, int n, TipLanesOutput& out) {
  static_assert(kSens || !kStab, "the stability measure needs the variations");
  const SegmentTable& first = *in.table[0];
  const std::vector<Segment>& segs = first.segments();
  const int tip_tube = first.tip_tube();
  const int columns = kSens ? n : 0;
  // Lanes past in.lanes repeat lane 0 (their results are dropped).
  const Segment* lane_segs[W];
  vd psi[kMaxTubes];
  for (int l = 0; l < W; ++l) {
    const int from = l < in.lanes ? l : 0;
    lane_segs[l] = in.table[from]->segments().data();
    for (int i = 0; i < n; ++i) psi[i][l] = in.psi[from][i];
  }
  // Per tube (the state of a tube between segments), as in tip_ivp.cpp.
  LaneTorsion<kSens> st, proximal;
  for (int i = 0; i < n; ++i) {
    st.theta[i] = psi[i];
    st.moment[i] = splat(0.0);
    proximal.theta[i] = psi[i];
    if constexpr (kSens)
      for (int col = 0; col < n; ++col) proximal.dtheta[i][col] = splat(col == i ? 1.0 : 0.0);
  }
  LaneTransform G, next;
  identity(G);
  LaneTorsion<kSens> y, k1, k2, k3, k4, tmp, ynew, k1new;
  // The Jacobi measure (tip_ivp.cpp's jacobi_det and note): the smallest det X(s)
  // and where, per lane; lanes held past their segment's steps note nothing.
  vd stability = splat(1.0), stability_s;
  for (int l = 0; l < W; ++l) stability_s[l] = in.table[l < in.lanes ? l : 0]->s_max();

  for (size_t k = segs.size(); k-- > 0;) {
    const Segment& seg = segs[k];
    const int m = seg.count;
    for (int c = 0; c < m; ++c) {
      const int i = seg.tube[c];
      if (seg.distal_ends & (1u << i)) {
        st.theta[i] = psi[i];
        st.moment[i] = splat(0.0);
        if constexpr (kSens)
          for (int col = 0; col < n; ++col) {
            st.dtheta[i][col] = splat(col == i ? 1.0 : 0.0);
            st.dmoment[i][col] = splat(0.0);
          }
      }
      y.theta[c] = st.theta[i];
      y.moment[c] = st.moment[i];
      if constexpr (kSens)
        for (int col = 0; col < n; ++col) {
          y.dtheta[c][col] = st.dtheta[i][col];
          y.dmoment[c][col] = st.dmoment[i][col];
        }
    }
    // Each lane's ends and steps of this segment, gathered once.
    vd s0, s1, steps;
    int lane_steps[W], most = 0;
    for (int l = 0; l < W; ++l) {
      s0[l] = lane_segs[l][k].s0;
      s1[l] = lane_segs[l][k].s1;
      lane_steps[l] = lane_segs[l][k].steps;
      steps[l] = lane_steps[l];
      most = std::max(most, lane_steps[l]);
    }
    const vd len = s1 - s0;

    if (seg.steps == 0) {
      if constexpr (kStab)
        for (int q = 1; q <= kStabilitySamples; ++q) {
          const vd t = len * q / kStabilitySamples;
          lane_note<kSens>(seg, n, proximal, y, t, s1 - t, nullptr, stability, stability_s);
        }
      if (kShape && seg.bending) {
        if (seg.curved >= 0) {
          int cc = 0;
          while (seg.tube[cc] != seg.curved) ++cc;
          // helix_segment(kappa, tau, theta_b - tau len, theta_b, len) * G.
          const vd tau = y.moment[cc] * seg.inv_kz[cc];
          const vd theta_b = y.theta[cc];
          const vd w[3] = {splat(0.0), seg.kk_over_K[cc] * len, tau * len};
          const vd v[3] = {splat(0.0), splat(0.0), len};
          LaneTransform e;
          lane_exp_se3(w, v, e);
          vd sb, cb, sa, ca;
          lane_sincos(-theta_b, sb, cb);
          lane_sincos(theta_b - tau * len, sa, ca);
          LaneTransform h;
          rotate_z_right(e, sb, cb, h);
          rotate_z_left(sa, ca, h);
          compose(h, G, next);
          G = next;
        } else {
          G.p[2] += len;
        }
      }
      for (int c = 0; c < m; ++c) {
        y.theta[c] -= y.moment[c] * seg.inv_kz[c] * len;
        if constexpr (kSens)
          for (int col = 0; col < columns; ++col) y.dtheta[c][col] -= y.dmoment[c][col] * seg.inv_kz[c] * len;
      }
    } else {
      bool uniform = true;
      for (int l = 0; l < W; ++l) uniform &= lane_steps[l] == most;
      const vd h = len / steps;
      const vd hs = -h;
      const vd w6 = hs / 6.0;
      vd u_top[2], u_bot[2], u_mid[2], scratch[2];
      lane_rhs<kSens>(seg, columns, y, k1, u_top);
      for (int step = 0; step < most; ++step) {
        lane_axpy<kSens>(m, columns, y, 0.5 * hs, k1, tmp);
        lane_rhs<kSens>(seg, columns, tmp, k2, scratch);
        lane_axpy<kSens>(m, columns, y, 0.5 * hs, k2, tmp);
        lane_rhs<kSens>(seg, columns, tmp, k3, scratch);
        lane_axpy<kSens>(m, columns, y, hs, k3, tmp);
        lane_rhs<kSens>(seg, columns, tmp, k4, scratch);
        lane_rk4<kSens>(m, columns, y, w6, k1, k2, k3, k4, ynew);
        // Lanes whose segment has no step `step` keep their state.
        // (Built lane by lane: GCC 12 fails on this vector comparison in one clone.)
        vl active;
        for (int l = 0; l < W; ++l) active[l] = step < lane_steps[l] ? -1 : 0;
        const vl* mask = uniform ? nullptr : &active;
        if constexpr (kStab)
          lane_note<kSens>(seg, n, proximal, ynew, splat(0.0), s1 - (step + 1) * h, mask, stability, stability_s);
        lane_rhs<kSens>(seg, columns, ynew, k1new, u_bot);
        if constexpr (kShape) {
          vd theta_mid[kMaxTubes];
          for (int c = 0; c < m; ++c)
            theta_mid[c] = 0.5 * (ynew.theta[c] + y.theta[c]) + 0.125 * h * (k1new.theta[c] - k1.theta[c]);
          lane_curvature(seg, theta_mid, u_mid);
          lane_magnus_step(u_bot, u_mid, u_top, h, G, next);
        }
        lane_take<kSens>(m, columns, mask, ynew, y);
        lane_take<kSens>(m, columns, mask, k1new, k1);
        if constexpr (kShape) {
          if (uniform) {
            G = next;
            u_top[0] = u_bot[0];
            u_top[1] = u_bot[1];
          } else {
            pick(active, next, G);
            u_top[0] = pick(active, u_bot[0], u_top[0]);
            u_top[1] = pick(active, u_bot[1], u_top[1]);
          }
        }
      }
    }
    for (int c = 0; c < m; ++c) {
      const int i = seg.tube[c];
      st.theta[i] = y.theta[c];
      st.moment[i] = y.moment[c];
      if constexpr (kSens)
        for (int col = 0; col < n; ++col) {
          st.dtheta[i][col] = y.dtheta[c][col];
          st.dmoment[i][col] = y.dmoment[c][col];
        }
      if (seg.proximal_ends & (1u << i)) {
        proximal.theta[i] = y.theta[c];
        if constexpr (kSens)
          for (int col = 0; col < n; ++col) proximal.dtheta[i][col] = y.dtheta[c][col];
      }
    }
  }
  if constexpr (kShape) {
    // tip = Rz(-proximal_1) G Rz(psi_tip).
    vd s0, c0, st_, ct;
    lane_sincos(-proximal.theta[0], s0, c0);
    lane_sincos(psi[tip_tube], st_, ct);
    rotate_z_right(G, st_, ct, next);
    rotate_z_left(s0, c0, next);
  }
  for (int l = 0; l < in.lanes; ++l) {
    for (int i = 0; i < n; ++i) {
      out.proximal[l][i] = proximal.theta[i][l];
      if constexpr (kSens)
        for (int col = 0; col < n; ++col) out.dproximal[l][i][col] = proximal.dtheta[i][col][l];
    }
    out.stability[l] = stability[l];
    out.stability_s[l] = stability_s[l];
    if constexpr (kShape) {
      Transform& t = out.tip[l];
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) t.R(a, b) = next.R[a][b][l];
        t.p[a] = next.p[a][l];
      }
    }
  }
}

using Pass = void (*)(const TipLanesInput&, int, TipLanesOutput&);
struct Kernel {
  Pass shape, shape_and_variation, stability;
};

#if CTRKIT_LANE_VARIANTS
// One function a variant and target: each inlines the whole pass for its target.
#define CTRKIT_LANE_KERNEL(ATTR, SUFFIX)                                                            \
  ATTR void shape_##SUFFIX(const TipLanesInput& in, int n, TipLanesOutput& out) {                   \
    lockstep_pass<true, false, false>(in, n, out);                                                  \
  }                                                                                                 \
  ATTR void shape_and_variation_##SUFFIX(const TipLanesInput& in, int n, TipLanesOutput& out) {     \
    lockstep_pass<true, true, false>(in, n, out);                                                   \
  }                                                                                                 \
  ATTR void stability_##SUFFIX(const TipLanesInput& in, int n, TipLanesOutput& out) {               \
    lockstep_pass<false, true, true>(in, n, out);                                                   \
  }
CTRKIT_LANE_KERNEL(CTRKIT_LANE_V4, v4)
CTRKIT_LANE_KERNEL(CTRKIT_LANE_V3, v3)
CTRKIT_LANE_KERNEL(CTRKIT_LANE_BASELINE, baseline)
#undef CTRKIT_LANE_KERNEL

const Kernel kKernels[] = {{shape_v4, shape_and_variation_v4, stability_v4},
                           {shape_v3, shape_and_variation_v3, stability_v3},
                           {shape_baseline, shape_and_variation_baseline, stability_baseline}};
constexpr LevelBuild kBuilds[] = {{"x86-64-v4", 4}, {"x86-64-v3", 3}, {"baseline", 0}};
#else
template <bool kShape, bool kSens, bool kStab>
void pass(const TipLanesInput& in, int n, TipLanesOutput& out) {
  lockstep_pass<kShape, kSens, kStab>(in, n, out);
}
const Kernel kKernels[] = {{pass<true, false, false>, pass<true, true, false>, pass<false, true, true>}};
constexpr LevelBuild kBuilds[] = {{"portable", 0}};
#endif
constexpr int kNumKernels = static_cast<int>(sizeof kKernels / sizeof kKernels[0]);
static_assert(sizeof kBuilds / sizeof kBuilds[0] == kNumKernels, "a name and level for each build");

// The variant in use: the best, decided on first use (a function-local static:
// thread-safe, and never in a loader's resolver); written again only by
// use_lane_variant (the tests, while no lane pass runs).
int& kernel_index() {
  static int k = best_build(kBuilds, kNumKernels);
  return k;
}

}  // namespace

void solve_tip_lanes(const TipLanesInput& in, int num_tubes, unsigned outputs, TipLanesOutput& out) {
  const Kernel& k = kKernels[kernel_index()];
  if (outputs & kTipStability)
    k.stability(in, num_tubes, out);
  else if (outputs & kTipSensitivity)
    k.shape_and_variation(in, num_tubes, out);
  else
    k.shape(in, num_tubes, out);
}

std::vector<const char*> lane_variants() { return runnable_builds(kBuilds, kNumKernels); }

const char* lane_variant() { return kBuilds[kernel_index()].name; }

bool use_lane_variant(const std::string& name) { return choose_build(kBuilds, kNumKernels, name, kernel_index()); }

}  // namespace ctrkit::detail

#else
#error "tip_lanes.cpp needs the GCC / Clang vector extensions"
#endif
