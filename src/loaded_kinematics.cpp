#include "ctrkit/loaded_kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/LU>

#include "ctrkit/backbone_step.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "number_text.hpp"
#include "shape_sampling.hpp"

namespace ctrkit {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr int L = kMaxLoadColumns;
constexpr int kMaxUnknowns = kMaxLoadedUnknowns;
// Newton shooting: below this residual (rad) the trials skip the variational
// equations and the Jacobian is updated by Broyden's formula (quadratic
// convergence has set in: one or two more steps), as long as each step cuts the
// squared residual by kSecantContraction.
constexpr double kSecantResidual = 1e-3;
constexpr double kSecantContraction = 1e-2;
// A warm start steps with the previous solution's Jacobian (and Broyden's update)
// while its residual is below this (rad): a start 1-2 mrad from that solution begins
// at 3e-4 to 2e-3 rad, and the first chord step cuts that 1000-fold; the contraction
// check above catches a Jacobian from too far away.
constexpr double kKeptJacobianResidual = 1e-2;
// A Newton trial from a residual below this (rad) usually converges: it measures
// the strain as well, which the final pass would otherwise repeat.
constexpr double kLastTrialResidual = 1e-5;
// A cold solve tries the whole load from the unloaded solution with this many
// Newton steps before it falls back to the zero-load solution and load levels.
constexpr int kDirectLoadIterations = 8;
// A tube's own break lies within this of the merged break of the segment table
// (which merges breaks closer than 1e-12 m).
constexpr double kBreakMatch = 4e-12;
// Step refinement for the load's share of the rate (see loaded_steps).
constexpr double kLoadRefinement = 2.0;
// Samples of the Jacobi determinant inside a twisting-only segment (where the
// variations are linear in s, so the determinant is a polynomial of low degree).
constexpr int kTwistSamples = 8;

using UnknownMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxUnknowns, kMaxUnknowns>;
using UnknownVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxUnknowns, 1>;
using ParamMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxUnknowns, L>;

// A magnitude rounded up to a power of two (0 stays 0). The step counts depend on
// the load only through these, so the discrete map is smooth in the load except
// where a magnitude crosses a power of two (finite differences and Newton see a
// smooth function).
double round_up_pow2(double x) {
  if (!(x > 0.0)) return 0.0;
  int e;
  std::frexp(x, &e);
  return std::ldexp(1.0, e);
}

// Integration steps of a bending segment under a load of magnitudes |F|, |M|:
// the unloaded bounds (segments.hpp) with the load's share of the backbone
// curvature, |w| / K <= (|M| + (s_max - s0) |F|) / K, and the elastica's
// wavenumber sqrt(|F| / K) added. With no load this is the segment's own count.
int loaded_steps(const Segment& seg, const LoadedParams& p, double fmag, double mmag,
                 double s_max, const IntegrationSettings& settings) {
  fmag = round_up_pow2(fmag);
  mmag = round_up_pow2(mmag);
  const double len = seg.s1 - seg.s0;
  double coupling = 0.0;
  for (int c = 0; c < p.count; ++c) coupling += std::fabs(p.kk_over_K[c]);
  const double load_curvature = (mmag + (s_max - seg.s0) * fmag) * p.inv_K;
  const double ub = coupling + load_curvature;
  // The load's share of the curvature varies along s (precurvature does not):
  // its steps are twice as fine, which keeps the loaded tip within a few 1e-9 m
  // at the default settings (the elastica test), as the unloaded solver is.
  double rate = std::max(ub, kLoadRefinement * std::max(load_curvature, std::sqrt(fmag * p.inv_K)));
  for (int c = 0; c < p.count; ++c)
    rate = std::max(rate, std::sqrt(std::fabs(p.kk[c]) * ub * p.inv_kz[c]));
  const double steps =
      std::max(std::ceil(len / settings.max_step), std::ceil(len * rate / settings.max_turn));
  const int count = static_cast<int>(std::min(std::max(1.0, steps), 1e6));
  return std::max(count, seg.steps);
}

// Parameters of a stretch from the sections of the tubes present there.
void params_from_sections(int count, const Section* const* sections, bool bending,
                          LoadedParams& p) {
  p.count = count;
  p.bending = bending;
  double K = 0.0;
  for (int c = 0; c < count; ++c) {
    const Section& sec = *sections[c];
    p.inv_kz[c] = 1.0 / sec.torsional_stiffness;
    p.kk[c] = bending ? sec.bending_stiffness * sec.curvature : 0.0;
    K += sec.bending_stiffness;
  }
  p.inv_K = K > 0.0 ? 1.0 / K : 0.0;
  for (int c = 0; c < count; ++c) p.kk_over_K[c] = p.kk[c] * p.inv_K;
}

}  // namespace

// Seeds of the variation columns: each column is the derivative with respect to
// one quantity, set by its seeds at the tip (distal angles, tip orientation,
// force, moment) or injected where the breaks of a translated tube move.
struct LoadedForwardKinematics::Columns {
  int count = 0;
  double dpsi[L][kMaxTubes];
  double drot[L][3];     // R_tip -> R_tip exp(drot^)
  double dforce[L][3];   // base frame
  double dmoment[L][3];  // base frame
  double doffset[L][kMaxTubes];
  bool offsets = false;  // some doffset is nonzero
  const SectionChange* dsection[L];  // per column: a change of every section, or null
  bool sections = false;             // some dsection is set

  void clear(int columns) {
    count = columns;
    offsets = false;
    sections = false;
    for (int k = 0; k < L; ++k) dsection[k] = nullptr;
    for (int k = 0; k < columns; ++k) {
      for (int i = 0; i < kMaxTubes; ++i) dpsi[k][i] = doffset[k][i] = 0.0;
      for (int j = 0; j < 3; ++j) drot[k][j] = dforce[k][j] = dmoment[k][j] = 0.0;
    }
  }
};

struct LoadedForwardKinematics::PassOutput {
  double proximal[kMaxTubes];          // theta_i(d_i)
  double dproximal[kMaxTubes][L];
  Transform G0;                        // g(0)^-1 g(tip)
  double eta0[6][L];                   // left variation of G0: dG0 = eta^ G0
  Vec3 force0, moment0;                // internal force and moment at s = 0, Bishop frame
  double stability = 1.0, stability_s = 0.0, base_det = 1.0;
  // The largest bending strain of the pass (strain passes only), its tube and arc length.
  double max_strain = 0.0, strain_s = 0.0;
  int strain_tube = -1;
};

struct LoadedForwardKinematics::Work {
  // Per-tube state of a pass (indexed by tube), the load state (f, w) and the
  // backbone variation eta (dG = eta^ G, left-trivialised).
  double theta[kMaxTubes], moment[kMaxTubes], load[6];
  double Stheta[kMaxTubes][L], Smoment[kMaxTubes][L], Sload[6][L], Seta[6][L];
  // Compact state of the segment being integrated, RK4 stages, variations.
  double y[kMaxLoadState], k1[kMaxLoadState], k2[kMaxLoadState], k3[kMaxLoadState],
      k4[kMaxLoadState], tmp[kMaxLoadState];
  double S[kMaxLoadState * L], K1[kMaxLoadState * L], K2[kMaxLoadState * L],
      K3[kMaxLoadState * L], K4[kMaxLoadState * L], T[kMaxLoadState * L];
  double Stop[kMaxLoadState * L], K1top[kMaxLoadState * L], Smid[(kMaxTubes + 3) * L];
  PassOutput out;
  // `out` is the pass at the solution Newton has just converged to (its load, no
  // closed forms; with the strain when `out_strain`): the final pass need not repeat it.
  bool out_at_solution = false, out_strain = false;
  Columns newton_columns, derivative_columns;
  std::vector<std::vector<double>> breaks;  // per tube: its breaks at the current offsets
  // Per boundary K (segs[K].s0; K = ns: the tip) and column: how far segs[K].s0
  // and segs[K-1].s1 move per unit of the column's translation, and the weight of
  // a stretch the boundary opens when it splits (see boundary_motion).
  std::vector<double> above_s0, below_s1, split;
  // The explicit change of the current segment's parameters per column (section
  // directions), and the index of each tube's first section among all sections.
  LoadedParams dP[L];
  int section_base[kMaxTubes + 1];
  // backbone_jacobians: the segments with breaks at the points, and what the pass
  // records there (G and its variation eta per column).
  SegmentTable point_table;
  int point_count = 0;
  const double* point_s = nullptr;
  bool point_found[kMaxBackbonePoints] = {};
  Transform point_G[kMaxBackbonePoints];
  double point_eta[kMaxBackbonePoints][6][L];
  explicit Work(const Robot& robot) : point_table(robot, kMaxBackbonePoints) {}
};

namespace {

using Work = LoadedForwardKinematics::Work;

// Copies the per-tube state of the tubes `tube[0..m)` into the compact arrays.
void gather(Work& W, const int* tube, int m, int columns) {
  for (int c = 0; c < m; ++c) {
    W.y[c] = W.theta[tube[c]];
    W.y[m + c] = W.moment[tube[c]];
  }
  for (int k = 0; k < 6; ++k) W.y[2 * m + k] = W.load[k];
  for (int col = 0; col < columns; ++col) {
    for (int c = 0; c < m; ++c) {
      W.S[c * L + col] = W.Stheta[tube[c]][col];
      W.S[(m + c) * L + col] = W.Smoment[tube[c]][col];
    }
    for (int k = 0; k < 6; ++k) W.S[(2 * m + k) * L + col] = W.Sload[k][col];
  }
}

void scatter(Work& W, const int* tube, int m, int columns) {
  for (int c = 0; c < m; ++c) {
    W.theta[tube[c]] = W.y[c];
    W.moment[tube[c]] = W.y[m + c];
  }
  for (int k = 0; k < 6; ++k) W.load[k] = W.y[2 * m + k];
  for (int col = 0; col < columns; ++col) {
    for (int c = 0; c < m; ++c) {
      W.Stheta[tube[c]][col] = W.S[c * L + col];
      W.Smoment[tube[c]][col] = W.S[(m + c) * L + col];
    }
    for (int k = 0; k < 6; ++k) W.Sload[k][col] = W.S[(2 * m + k) * L + col];
  }
}

// det X at the current point: rows the tube angles (compact rows for the tubes
// of the segment being integrated, else the per-tube state) and the orientation
// drot - A^T eta_omega, A = G.R; columns the first n + 3 (psi, tip rotation).
double jacobi_det(const Work& W, const double (*drot)[3], int n, const int* tube, int m,
                  bool compact, const Mat3& A) {
  const int u = n + 3;
  UnknownMatrix X(u, u);
  for (int col = 0; col < u; ++col) {
    for (int i = 0; i < n; ++i) X(i, col) = W.Stheta[i][col];
    Vec3 eta;
    for (int k = 0; k < 3; ++k) eta[k] = W.Seta[k][col];
    if (compact)
      for (int c = 0; c < m; ++c) X(tube[c], col) = W.S[c * L + col];
    const Vec3 rot = Vec3(drot[col][0], drot[col][1], drot[col][2]) - A.transpose() * eta;
    for (int k = 0; k < 3; ++k) X(n + k, col) = rot[k];
  }
  return Eigen::PartialPivLU<UnknownMatrix>(X).determinant();
}

// Derivatives of the whole per-tube state for the stretch parameters p of the
// tubes tube[0..m): dtheta, dmoment per tube (0 for absent tubes), dload, and
// the twist xi = (u_b, 0, 0, 0, 1) of the backbone (0 where it does not bend).
struct FullRate {
  double theta[kMaxTubes], moment[kMaxTubes], load[6], xi[6];
};

void full_rate(const Work& W, const LoadedParams& p, const int* tube, int n, FullRate& r) {
  for (int i = 0; i < n; ++i) r.theta[i] = r.moment[i] = 0.0;
  for (int k = 0; k < 6; ++k) r.load[k] = r.xi[k] = 0.0;
  if (p.count <= 0 || p.count > kMaxTubes) return;
  const int m = p.count;
  double y[kMaxLoadState], dy[kMaxLoadState], ub[2];
  for (int c = 0; c < m; ++c) {
    y[c] = W.theta[tube[c]];
    y[m + c] = W.moment[tube[c]];
  }
  for (int k = 0; k < 6; ++k) y[2 * m + k] = W.load[k];
  loaded_rhs<false>(p, y, dy, ub);
  for (int c = 0; c < m; ++c) {
    r.theta[tube[c]] = dy[c];
    r.moment[tube[c]] = dy[m + c];
  }
  for (int k = 0; k < 6; ++k) r.load[k] = dy[2 * m + k];
  if (p.bending) {
    r.xi[0] = ub[0];
    r.xi[1] = ub[1];
    r.xi[5] = 1.0;
  }
}


// The change of a segment's parameters along a direction of the section
// parameters: d(1/k_z), d(k_xy kappa), d(k_xy kappa / K), d(1/K).
void params_change(const Segment& seg, const LoadedParams& p, const SectionChange* dir,
                   const Robot& robot, const int* section_base, LoadedParams& dp) {
  dp.count = p.count;
  dp.bending = p.bending;
  double dK = 0.0;
  for (int c = 0; c < seg.count; ++c) {
    const int i = seg.tube[c];
    const Section& sec = *seg.section[c];
    const SectionChange& d =
        dir[section_base[i] + static_cast<int>(seg.section[c] - robot.tube(i).sections.data())];
    dp.inv_kz[c] = -d.torsional_stiffness * p.inv_kz[c] * p.inv_kz[c];
    dp.kk[c] = p.bending ? d.bending_stiffness * sec.curvature + sec.bending_stiffness * d.curvature
                         : 0.0;
    dK += d.bending_stiffness;
  }
  dp.inv_K = -dK * p.inv_K * p.inv_K;
  for (int c = 0; c < seg.count; ++c)
    dp.kk_over_K[c] = (dp.kk[c] - p.kk_over_K[c] * dK) * p.inv_K;
}

// The explicit part of u_b's change for a parameter change dp, at angles theta
// and moment w.
void explicit_curvature_change(const LoadedParams& dp, const double* theta, const double* w,
                               double du[2]) {
  du[0] = w[0] * dp.inv_K;
  du[1] = w[1] * dp.inv_K;
  for (int c = 0; c < dp.count; ++c) {
    double sn, cs;
    fast_sincos(theta[c], sn, cs);
    du[0] -= dp.kk_over_K[c] * sn;
    du[1] += dp.kk_over_K[c] * cs;
  }
}

// Adds the explicit derivative of the right-hand side with respect to a
// parameter change dp to column `col` of dS (the variational equation of a
// parameter is dS' = A S + df/dp).
void add_explicit_rate(const LoadedParams& p, const LoadedParams& dp, const double* y,
                       const double ub[2], int col, double* dS) {
  const int m = p.count, iF = 2 * m, iW = 2 * m + 3;
  for (int c = 0; c < m; ++c) dS[c * L + col] += y[m + c] * dp.inv_kz[c];
  if (!p.bending) return;
  double du[2];
  explicit_curvature_change(dp, y, y + iW, du);
  for (int c = 0; c < m; ++c) {
    double sn, cs;
    fast_sincos(y[c], sn, cs);
    dS[(m + c) * L + col] +=
        dp.kk[c] * (cs * ub[0] + sn * ub[1]) + p.kk[c] * (cs * du[0] + sn * du[1]);
  }
  const double fx = y[iF], fy = y[iF + 1], fz = y[iF + 2];
  const double wx = y[iW], wy = y[iW + 1], wz = y[iW + 2];
  dS[iF * L + col] += -du[1] * fz;
  dS[(iF + 1) * L + col] += du[0] * fz;
  dS[(iF + 2) * L + col] += -(du[0] * fy - du[1] * fx);
  dS[iW * L + col] += -du[1] * wz;
  dS[(iW + 1) * L + col] += du[0] * wz;
  dS[(iW + 2) * L + col] += -(du[0] * wy - du[1] * wx);
}

// A load is refused when even the stiffest cross-section the robot has (every
// tube's stiffest section together) over its whole length would carry it at
// F L^2 / EI > kMaxLoadScale or M L / EI > kMaxLoadScale: no elastic tube
// survives that (the elastica curls into a radius of L / 100), the step rule
// would ask for up to 1e6 steps a segment, and it is almost always a unit mistake.
constexpr double kMaxLoadScale = 1e4;

// The load check's bending scale, a robot constant: EI summed over every tube's
// stiffest section, and the longest tube.
void bending_scale(const Robot& robot, double& ei, double& length) {
  ei = 0.0;
  length = 0.0;
  for (int i = 0; i < robot.num_tubes(); ++i) {
    double stiffest = 0.0;
    for (const Section& s : robot.tube(i).sections) stiffest = std::max(stiffest, s.bending_stiffness);
    ei += stiffest;
    length = std::max(length, robot.tube(i).length());
  }
}

void check_load_scale(const Robot& robot, const TipWrench& load, double ei, double length) {
  // stableNorm: 1e300 N is named as such, not as the inf its squares overflow to.
  const double fn = load.force.stableNorm(), mn = load.moment.stableNorm();
  const double f = fn * length * length / ei, m = mn * length / ei;
  if (f <= kMaxLoadScale && m <= kMaxLoadScale) return;
  const bool by_force = f > kMaxLoadScale;
  throw InputError(
      "robot '" + robot.name() + "': the tip " + (by_force ? "force " : "moment ") +
      detail::format_g(by_force ? fn : mn, 6) +
      (by_force ? " N is " : " N m is ") + detail::format_g(by_force ? f : m, 3) +
      " times the robot's bending scale (" + (by_force ? "EI / L^2 = " : "EI / L = ") +
      detail::format_g(by_force ? ei / (length * length) : ei / length, 3) +
      (by_force ? " N" : " N m") + ", EI summed over the tubes' stiffest sections, L the longest tube), beyond " +
      detail::format_g(kMaxLoadScale, 3) +
      " that no elastic tube carries; check the robot file's units (E in Pa, diameters and lengths in m)");
}

}  // namespace

void check_tip_load(const Robot& robot, const TipWrench& load) {
  double ei = 0.0, length = 0.0;
  bending_scale(robot, ei, length);
  check_load_scale(robot, load, ei, length);
}

LoadedForwardKinematics::LoadedForwardKinematics(const Robot& robot, LoadedFKSettings settings)
    : robot_(&robot), settings_(settings), table_(robot), work_(new Work(robot)) {
  if (!(settings_.tolerance > 0.0 && settings_.tolerance < 1.0))
    throw InputError("loaded FK tolerance must be in (0, 1) rad");
  if (settings_.max_iterations < 1 || settings_.max_iterations > 10000)
    throw InputError("loaded FK max_iterations must be in [1, 10000]");
  if (settings_.max_load_levels < 1 || settings_.max_load_levels > 10000)
    throw InputError("loaded FK max_load_levels must be in [1, 10000]");
  if (settings_.max_passes < 10 || settings_.max_passes > 10000000)
    throw InputError("loaded FK max_passes must be in [10, 10000000]");
  if (!(settings_.max_steps >= 1000 && settings_.max_steps <= 1e12))
    throw InputError("loaded FK max_steps must be in [1000, 1e12]");
  bending_scale(robot, scale_ei_, scale_length_);
  if (!(settings_.max_strain >= 0.0 && settings_.max_strain <= 1.0))
    throw InputError("loaded FK max_strain must be in [0, 1] (0: no limit)");
  if (settings_.cold_coarsening < 1 || settings_.cold_coarsening > 64)
    throw InputError("loaded FK cold_coarsening must be in [1, 64] (1: off)");
  for (int i = 0; i < robot.num_tubes(); ++i) {
    radius_[i] = 0.5 * robot.tube(i).outer_diameter;
    strain_known_ = strain_known_ || radius_[i] > 0.0;
  }
  {
    // The unloaded solve starts every cold solve: it is the same boundary-value
    // problem at zero load, several times cheaper than this solver's shooting there.
    FKSettings fk;
    fk.integration = settings_.integration;
    fk.cold_search = settings_.cold_search;
    fk.max_iterations = settings_.max_iterations;
    unloaded_ = std::make_unique<ForwardKinematics>(robot, fk);
  }
  // Not with the branch search: its choice of branch is the fine grid's to make.
  if (settings_.cold_coarsening > 1 && !settings_.cold_search && !robot.description().relative_stiffness) {
    LoadedFKSettings coarse = settings_;
    const double c = settings_.cold_coarsening;
    coarse.cold_coarsening = 1;
    // Within the settings' valid ranges: a grid already near the coarsest gains
    // little from a coarser one, and below 2x none is made.
    coarse.integration.max_step = std::min(kMaxIntegrationStep, c * settings_.integration.max_step);
    coarse.integration.max_turn = std::min(kMaxIntegrationTurn, c * settings_.integration.max_turn);
    const double gained = std::min(coarse.integration.max_step / settings_.integration.max_step,
                                   coarse.integration.max_turn / settings_.integration.max_turn);
    if (coarse.integration.tolerance > 0.0)
      coarse.integration.tolerance = std::min(1e-3, coarse.integration.tolerance * c * c * c * c);
    if (gained >= 2.0) {
      coarse_ = std::make_unique<LoadedForwardKinematics>(robot, coarse);
      coarse_->direct_only_ = true;  // where the load needs levels, the fine grid's own
    }
  }
  const int n = robot.num_tubes();
  Work& W = *work_;
  W.section_base[0] = 0;
  for (int i = 0; i < n; ++i)
    W.section_base[i + 1] = W.section_base[i] + static_cast<int>(robot.tube(i).sections.size());
  W.breaks.resize(static_cast<size_t>(n));
  size_t nbreaks = 2 + kMaxBackbonePoints;
  for (int i = 0; i < n; ++i) nbreaks += robot.tube(i).sections.size() + 1;
  W.above_s0.assign(nbreaks * L, 0.0);
  W.below_s1.assign(nbreaks * L, 0.0);
  W.split.assign(nbreaks * L, 0.0);
  for (int i = 0; i < n; ++i) W.breaks[static_cast<size_t>(i)].reserve(robot.tube(i).sections.size() + 1);
  // Newton's columns: the distal angles, then the tip orientation.
  W.newton_columns.clear(n + 3);
  for (int i = 0; i < n; ++i) W.newton_columns.dpsi[i][i] = 1.0;
  for (int j = 0; j < 3; ++j) W.newton_columns.drot[n + j][j] = 1.0;
}

LoadedForwardKinematics::~LoadedForwardKinematics() = default;

void LoadedForwardKinematics::set_offsets(const double* offset) {
  const int n = robot_->num_tubes();
  bool same = built_;
  for (int i = 0; i < n && same; ++i) same = offset_[i] == offset[i];
  if (same) return;
  for (int i = 0; i < n; ++i) offset_[i] = offset[i];
  table_.build(offset_, settings_.integration);
  built_ = true;
  for (int i = 0; i < n; ++i) {
    std::vector<double>& b = work_->breaks[static_cast<size_t>(i)];
    b.clear();
    double s = offset_[i];
    b.push_back(s);
    for (const Section& sec : robot_->tube(i).sections) b.push_back(s += sec.length);
  }
}

void LoadedForwardKinematics::boundary_motion(const SegmentTable& table, const Columns& columns) {
  Work& W = *work_;
  const int n = robot_->num_tubes();
  const std::vector<Segment>& segs = table.segments();
  const int ns = static_cast<int>(segs.size());
  for (int K = 0; K <= ns; ++K) {
    const double b = K < ns ? segs[static_cast<size_t>(K)].s0 : table.s_max();
    // Members of the break: the tubes with a break here, and s = 0 (fixed).
    bool member[kMaxTubes];
    for (int j = 0; j < n; ++j) {
      member[j] = false;
      for (double x : W.breaks[static_cast<size_t>(j)]) member[j] |= std::fabs(x - b) <= kBreakMatch;
    }
    const bool at_zero = std::fabs(b) <= kBreakMatch;
    for (int col = 0; col < columns.count; ++col) {
      double w = 0.0;
      bool fixed = at_zero;
      for (int j = 0; j < n; ++j) {
        if (!member[j]) continue;
        if (columns.doffset[col][j] != 0.0)
          w = columns.doffset[col][j];  // one joint moves all its tubes alike
        else
          fixed = true;
      }
      const size_t x = static_cast<size_t>(K * L + col);
      W.above_s0[x] = W.below_s1[x] = W.split[x] = 0.0;
      if (w == 0.0) continue;
      if (!fixed) {
        // The whole break moves: the segments on both sides change length.
        W.above_s0[x] = W.below_s1[x] = w;
      } else {
        // The moving tubes' break leaves the others' behind: a stretch of length
        // |w| per unit opens on the side it moves to, and that side's segment
        // shrinks by as much.
        W.split[x] = w;
        (w > 0.0 ? W.above_s0[x] : W.below_s1[x]) = w;
      }
    }
  }
}

void LoadedForwardKinematics::pass(const SegmentTable& table, const double* psi,
                                   const Mat3& tip_bishop, const TipWrench& load,
                                   bool closed_form, const Columns* columns, PassOutput& out,
                                   ShapeRecorder* recorder, bool stability, bool strain) {
  Work& W = *work_;
  W.out_at_solution = false;
  const int n = robot_->num_tubes();
  const std::vector<Segment>& segs = table.segments();
  const int ns = static_cast<int>(segs.size());
  const int tip_tube = table.tip_tube();
  const double s_max = table.s_max();
  const int ncol = columns != nullptr ? columns->count : 0;
  const bool moving = ncol > 0 && columns->offsets;
  const IntegrationSettings& integration = settings_.integration;
  const double fmag = load.force.norm(), mmag = load.moment.norm();
  if (moving) boundary_motion(table, *columns);

  // Tip conditions: the wrench in the tip's Bishop frame.
  const Mat3 Rt = tip_bishop.transpose();
  const Vec3 f_tip = Rt * load.force, w_tip = Rt * load.moment;
  for (int i = 0; i < n; ++i) {
    W.theta[i] = psi[i];
    W.moment[i] = 0.0;
  }
  for (int k = 0; k < 3; ++k) {
    W.load[k] = f_tip[k];
    W.load[3 + k] = w_tip[k];
  }
  for (int col = 0; col < ncol; ++col) {
    const Vec3 rot(columns->drot[col][0], columns->drot[col][1], columns->drot[col][2]);
    const Vec3 df = Rt * Vec3(columns->dforce[col][0], columns->dforce[col][1],
                              columns->dforce[col][2]) + f_tip.cross(rot);
    const Vec3 dw = Rt * Vec3(columns->dmoment[col][0], columns->dmoment[col][1],
                              columns->dmoment[col][2]) + w_tip.cross(rot);
    for (int i = 0; i < n; ++i) {
      W.Stheta[i][col] = columns->dpsi[col][i];
      W.Smoment[i][col] = 0.0;
    }
    for (int k = 0; k < 3; ++k) {
      W.Sload[k][col] = df[k];
      W.Sload[3 + k][col] = dw[k];
    }
    for (int k = 0; k < 6; ++k) W.Seta[k][col] = 0.0;
  }
  Transform G;  // g(s)^-1 g(tip)
  out.stability = 1.0;
  out.stability_s = s_max;
  auto note_det = [&](double det, double s) {
    if (det < out.stability) {
      out.stability = det;
      out.stability_s = s;
    }
  };
  if (recorder != nullptr) recorder->record(s_max, G, W.theta);
  // Bending strain at a node of a bending segment: every tube there bends with the
  // backbone (curvature u, Bishop frame), its precurvature kappa (-sin theta, cos theta);
  // the strain at its outer surface is OD / 2 |u - that| (tubes without a diameter: none).
  out.max_strain = 0.0;
  out.strain_tube = -1;
  out.strain_s = s_max;
  auto note_strain = [&](const Segment& seg, const double* theta, const double* u, double s) {
    for (int c = 0; c < seg.count; ++c) {
      const int i = seg.tube[c];
      if (!(radius_[i] > 0.0)) continue;
      const double kappa = seg.section[c]->curvature;
      double sn = 0.0, cs = 1.0;
      if (kappa != 0.0) fast_sincos(theta[c], sn, cs);
      const double e = radius_[i] * std::hypot(u[0] + kappa * sn, u[1] - kappa * cs);
      if (e > out.max_strain || out.strain_tube < 0) {
        out.max_strain = e;
        out.strain_tube = i;
        out.strain_s = s;
      }
    }
  };

  // A boundary that splits (a moving tube's break leaving another break behind)
  // opens a stretch of length |w| dq on the side it moves to, in which the moving
  // tubes have their sections from the other side of the break. Integrated
  // backward over that stretch, the state changes by -|w| f_stretch dq and the
  // backbone by eta += |w| xi_stretch dq.
  auto open_stretch = [&](int K) {
    const Segment* above = K < ns ? &segs[static_cast<size_t>(K)] : nullptr;
    const Segment* below = K > 0 ? &segs[static_cast<size_t>(K - 1)] : nullptr;
    const double b = above != nullptr ? above->s0 : s_max;
    for (int col = 0; col < ncol; ++col) {
      const double w = W.split[static_cast<size_t>(K * L + col)];
      if (w == 0.0) continue;
      auto moved = [&](int j) {
        if (columns->doffset[col][j] == 0.0) return false;
        for (double x : W.breaks[static_cast<size_t>(j)])
          if (std::fabs(x - b) <= kBreakMatch) return true;
        return false;
      };
      // The stretch lies on the side the break moves to; the others keep that
      // side's sections, the moving tubes bring theirs from the other side.
      const Segment* side = w > 0.0 ? above : below;
      const Segment* other = w > 0.0 ? below : above;
      const bool bending = side != nullptr ? side->bending : w > 0.0;
      int tubes[kMaxTubes];
      const Section* sections[kMaxTubes];
      int count = 0;
      if (side != nullptr)
        for (int c = 0; c < side->count; ++c)
          if (!moved(side->tube[c])) {
            tubes[count] = side->tube[c];
            sections[count++] = side->section[c];
          }
      if (other != nullptr)
        for (int c = 0; c < other->count; ++c)
          if (moved(other->tube[c])) {
            tubes[count] = other->tube[c];
            sections[count++] = other->section[c];
          }
      LoadedParams p;
      params_from_sections(count, sections, bending, p);
      FullRate r;
      full_rate(W, p, tubes, n, r);
      const double a = std::fabs(w);
      for (int i = 0; i < n; ++i) {
        W.Stheta[i][col] -= a * r.theta[i];
        W.Smoment[i][col] -= a * r.moment[i];
      }
      for (int k = 0; k < 6; ++k) {
        W.Sload[k][col] -= a * r.load[k];
        W.Seta[k][col] += a * r.xi[k];
      }
    }
  };

  double u_top[2], u_bot[2], u_mid[2], scratch[2];
  double du_top[2][L], du_bot[2][L], du_mid[2][L], dh[L], dhs[L];
  for (int k = ns; k-- > 0;) {
    const Segment& seg = segs[static_cast<size_t>(k)];
    const int m = seg.count;
    // Tubes whose distal end is here start with their distal angle and no
    // torsional moment, except the tip tube, which carries the wrench's twist.
    for (int c = 0; c < m; ++c) {
      const int i = seg.tube[c];
      if (!(seg.distal_ends & (1u << i))) continue;
      W.theta[i] = psi[i];
      W.moment[i] = i == tip_tube ? W.load[5] : 0.0;
      for (int col = 0; col < ncol; ++col) {
        W.Stheta[i][col] = columns->dpsi[col][i];
        W.Smoment[i][col] = i == tip_tube ? W.Sload[5][col] : 0.0;
      }
    }
    if (moving) open_stretch(k + 1);

    LoadedParams P;
    loaded_params(seg, P);
    gather(W, seg.tube, m, ncol);
    const bool sections = ncol > 0 && columns->sections;
    if (sections)
      for (int col = 0; col < ncol; ++col)
        if (columns->dsection[col] != nullptr)
          params_change(seg, P, columns->dsection[col], *robot_, W.section_base, W.dP[col]);
    const double len = seg.s1 - seg.s0;
    const int iW = 2 * m + 3, D = 2 * m + 6;
    // Change of the segment's length per unit of each column (translations).
    double dlen[L];
    bool stretched = false;
    for (int col = 0; col < ncol; ++col) {
      dlen[col] = moving ? W.below_s1[static_cast<size_t>((k + 1) * L + col)] -
                               W.above_s0[static_cast<size_t>(k * L + col)]
                         : 0.0;
      stretched |= dlen[col] != 0.0;
    }

    if (!seg.bending) {
      // Twisting only: moments constant, angles linear in s.
      const int pieces = stability ? kTwistSamples : 1;
      const double piece = len / pieces;
      for (int q = 0; q < pieces; ++q) {
        for (int c = 0; c < m; ++c) {
          const double rate = W.y[m + c] * P.inv_kz[c];
          W.y[c] -= rate * piece;
          for (int col = 0; col < ncol; ++col)
            W.S[c * L + col] -= W.S[(m + c) * L + col] * P.inv_kz[c] * piece +
                                rate * dlen[col] / pieces;
          if (sections)
            for (int col = 0; col < ncol; ++col)
              if (columns->dsection[col] != nullptr)
                W.S[c * L + col] -= W.y[m + c] * W.dP[col].inv_kz[c] * piece;
        }
        if (stability)
          note_det(jacobi_det(W, columns->drot, n, seg.tube, m, true, G.R),
                   seg.s1 - (q + 1) * piece);
      }
    } else if (closed_form && seg.steps == 0) {
      // No load, no torsional coupling: the unloaded closed form (a helix).
      if (seg.curved >= 0) {
        int cc = 0;
        while (seg.tube[cc] != seg.curved) ++cc;
        if (strain) {
          // |u| = |kk / K| along the helix: the curved tube straightened by (1 - k / K) of its
          // precurvature, the others bent by |u| (they have none).
          const double u = std::fabs(P.kk_over_K[cc]);
          for (int c = 0; c < m; ++c) {
            const int i = seg.tube[c];
            if (!(radius_[i] > 0.0)) continue;
            const double e = radius_[i] * (c == cc ? std::fabs(std::fabs(seg.section[c]->curvature) - u) : u);
            if (e > out.max_strain || out.strain_tube < 0) {
              out.max_strain = e;
              out.strain_tube = i;
              out.strain_s = seg.s1;
            }
          }
        }
        const double tau = W.y[m + cc] * P.inv_kz[cc];
        const double theta_b = W.y[cc];
        G = helix_segment(P.kk_over_K[cc], tau, theta_b - tau * len, theta_b, len) * G;
      } else {
        Transform t;
        t.p = Vec3(0.0, 0.0, len);
        G = t * G;
      }
      for (int c = 0; c < m; ++c) W.y[c] -= W.y[m + c] * P.inv_kz[c] * len;
    } else {
      const int steps = loaded_steps(seg, P, fmag, mmag, s_max, integration);
      last_.steps += steps;
      const double h = len / steps, hs = -h, w6 = hs / 6.0;
      for (int col = 0; col < ncol; ++col) {
        dh[col] = dlen[col] / steps;
        dhs[col] = -dh[col];
      }
      auto rhs = [&](const double* y, double* dy, double* ub, const double* S, double* dS) {
        if (ncol > 0)
          loaded_rhs<true>(P, y, dy, ub, ncol, S, dS);
        else
          loaded_rhs<false>(P, y, dy, ub);
        if (sections)
          for (int col = 0; col < ncol; ++col)
            if (columns->dsection[col] != nullptr) add_explicit_rate(P, W.dP[col], y, ub, col, dS);
      };
      // The explicit part of the curvature nodes' change (section directions).
      auto add_explicit_du = [&](const double* theta, const double* w, double du[2][L]) {
        if (!sections) return;
        for (int col = 0; col < ncol; ++col)
          if (columns->dsection[col] != nullptr) {
            double e[2];
            explicit_curvature_change(W.dP[col], theta, w, e);
            du[0][col] += e[0];
            du[1][col] += e[1];
          }
      };
      // tmp = y + a dy, and its variation (with the variation of a when the
      // step length changes: a = frac * hs).
      auto stage = [&](const double* dy, const double* dS, double frac) {
        const double a = frac * hs;
        for (int r = 0; r < D; ++r) W.tmp[r] = W.y[r] + a * dy[r];
        for (int r = 0; r < D; ++r)
          for (int col = 0; col < ncol; ++col)
            W.T[r * L + col] = W.S[r * L + col] + a * dS[r * L + col];
        if (stretched)
          for (int r = 0; r < D; ++r)
            for (int col = 0; col < ncol; ++col) W.T[r * L + col] += frac * dhs[col] * dy[r];
      };
      rhs(W.y, W.k1, u_top, W.S, W.K1);
      if (strain) note_strain(seg, W.y, u_top, seg.s1);
      if (ncol > 0) {
        loaded_curvature_variation(P, W.y, W.S, W.S + iW * L, ncol, du_top[0], du_top[1]);
        add_explicit_du(W.y, W.y + iW, du_top);
      }
      for (int step = 0; step < steps; ++step) {
        stage(W.k1, W.K1, 0.5);
        rhs(W.tmp, W.k2, scratch, W.T, W.K2);
        stage(W.k2, W.K2, 0.5);
        rhs(W.tmp, W.k3, scratch, W.T, W.K3);
        stage(W.k3, W.K3, 1.0);
        rhs(W.tmp, W.k4, scratch, W.T, W.K4);
        double theta_top[kMaxTubes], dtheta_top[kMaxTubes], w_top[3], dw_top[3];
        for (int c = 0; c < m; ++c) {
          theta_top[c] = W.y[c];
          dtheta_top[c] = W.k1[c];
        }
        for (int j = 0; j < 3; ++j) {
          w_top[j] = W.y[iW + j];
          dw_top[j] = W.k1[iW + j];
        }
        if (ncol > 0)
          for (int x = 0; x < D * L; ++x) {
            W.Stop[x] = W.S[x];
            W.K1top[x] = W.K1[x];
          }
        for (int r = 0; r < D; ++r) {
          const double sum = W.k1[r] + 2.0 * (W.k2[r] + W.k3[r]) + W.k4[r];
          W.y[r] += w6 * sum;
          if (stretched)
            for (int col = 0; col < ncol; ++col) W.S[r * L + col] += dhs[col] / 6.0 * sum;
        }
        for (int r = 0; r < D; ++r)
          for (int col = 0; col < ncol; ++col) {
            const int x = r * L + col;
            W.S[x] += w6 * (W.K1[x] + 2.0 * (W.K2[x] + W.K3[x]) + W.K4[x]);
          }
        // Derivative at the new point: next step's first stage, and the lower node.
        rhs(W.y, W.k1, u_bot, W.S, W.K1);
        if (strain) note_strain(seg, W.y, u_bot, seg.s1 - (step + 1) * h);
        // Middle node from the cubic Hermite interpolants of the step.
        double theta_mid[kMaxTubes], w_mid[3];
        for (int c = 0; c < m; ++c)
          theta_mid[c] = 0.5 * (W.y[c] + theta_top[c]) + 0.125 * h * (W.k1[c] - dtheta_top[c]);
        for (int j = 0; j < 3; ++j)
          w_mid[j] = 0.5 * (W.y[iW + j] + w_top[j]) + 0.125 * h * (W.k1[iW + j] - dw_top[j]);
        loaded_curvature(P, theta_mid, w_mid, u_mid);
        Vec3 om, ov;
        magnus_twist(u_bot, u_mid, u_top, h, om, ov);
        const Transform g = exp_se3(om, ov);
        G = g * G;
        if (ncol > 0) {
          // The backbone's variation through this Magnus step, exactly:
          // eta <- Ad_g eta + J(Omega) dOmega.
          loaded_curvature_variation(P, W.y, W.S, W.S + iW * L, ncol, du_bot[0], du_bot[1]);
          add_explicit_du(W.y, W.y + iW, du_bot);
          // Rows of the middle node's variation: angles, then w.
          for (int c = 0; c < m; ++c)
            for (int col = 0; col < ncol; ++col) {
              const int x = c * L + col;
              W.Smid[x] = 0.5 * (W.S[x] + W.Stop[x]) + 0.125 * h * (W.K1[x] - W.K1top[x]) +
                          0.125 * dh[col] * (W.k1[c] - dtheta_top[c]);
            }
          for (int j = 0; j < 3; ++j)
            for (int col = 0; col < ncol; ++col) {
              const int x = (iW + j) * L + col;
              W.Smid[(m + j) * L + col] =
                  0.5 * (W.S[x] + W.Stop[x]) + 0.125 * h * (W.K1[x] - W.K1top[x]) +
                  0.125 * dh[col] * (W.k1[iW + j] - dw_top[j]);
            }
          loaded_curvature_variation(P, theta_mid, W.Smid, W.Smid + m * L, ncol, du_mid[0],
                                     du_mid[1]);
          add_explicit_du(theta_mid, w_mid, du_mid);
          Mat3 Jw, Q;
          se3_left_jacobian(om, ov, Jw, Q);
          for (int col = 0; col < ncol; ++col) {
            const double a[2] = {du_bot[0][col], du_bot[1][col]};
            const double mm[2] = {du_mid[0][col], du_mid[1][col]};
            const double b[2] = {du_top[0][col], du_top[1][col]};
            Vec3 dw, dv;
            magnus_twist_variation(u_bot, u_mid, u_top, h, a, mm, b, dh[col], dw, dv);
            const Vec3 ew(W.Seta[0][col], W.Seta[1][col], W.Seta[2][col]);
            const Vec3 ev(W.Seta[3][col], W.Seta[4][col], W.Seta[5][col]);
            const Vec3 Rew = g.R * ew;
            const Vec3 nw = Rew + Jw * dw;
            const Vec3 nv = g.R * ev + g.p.cross(Rew) + Q * dw + Jw * dv;
            for (int j = 0; j < 3; ++j) {
              W.Seta[j][col] = nw[j];
              W.Seta[3 + j][col] = nv[j];
            }
            du_top[0][col] = du_bot[0][col];
            du_top[1][col] = du_bot[1][col];
          }
        }
        u_top[0] = u_bot[0];
        u_top[1] = u_bot[1];
        if (stability)
          note_det(jacobi_det(W, columns->drot, n, seg.tube, m, true, G.R),
                   seg.s1 - (step + 1) * h);
      }
    }
    scatter(W, seg.tube, m, ncol);
    if (recorder != nullptr && seg.bending) recorder->record(seg.s0, G, W.theta);
    if (W.point_count > 0 && seg.bending)
      for (int p = 0; p < W.point_count; ++p)
        if (!W.point_found[p] && std::fabs(W.point_s[p] - seg.s0) <= kBreakMatch) {
          W.point_found[p] = true;
          W.point_G[p] = G;
          for (int r = 0; r < 6; ++r)
            for (int col = 0; col < ncol; ++col) W.point_eta[p][r][col] = W.Seta[r][col];
        }
  }
  if (moving) open_stretch(0);
  if (stability) {
    out.base_det = jacobi_det(W, columns->drot, n, nullptr, 0, false, G.R);
    note_det(out.base_det, table.s_min());
  }

  for (int i = 0; i < n; ++i) {
    out.proximal[i] = W.theta[i];
    for (int col = 0; col < ncol; ++col) out.dproximal[i][col] = W.Stheta[i][col];
  }
  out.G0 = G;
  for (int k = 0; k < 6; ++k)
    for (int col = 0; col < ncol; ++col) out.eta0[k][col] = W.Seta[k][col];
  out.force0 = Vec3(W.load[0], W.load[1], W.load[2]);
  out.moment0 = Vec3(W.load[3], W.load[4], W.load[5]);
}

namespace {
[[noreturn]] void throw_relative(const Robot& robot) {
  throw InputError(
      "robot '" + robot.name() +
      "' gives relative stiffnesses (relative_EI): a load needs the bending stiffness in "
      "N m^2 (EI, or E with the tube diameters)");
}

}  // namespace

// residual (n + 3) and, when non-null, its Jacobian (column-major) with respect
// to (psi, tip rotation update).
void LoadedForwardKinematics::evaluate(const double* psi, const Mat3& tip_bishop,
                                       const TipWrench& load, double* residual,
                                       double* jacobian, bool strain) {
  Work& W = *work_;
  const int n = robot_->num_tubes(), u = n + 3;
  pass(table_, psi, tip_bishop, load, false, jacobian != nullptr ? &W.newton_columns : nullptr,
       W.out, nullptr, false, strain);
  W.out_strain = strain;
  ++last_.passes;
  const PassOutput& o = W.out;
  for (int i = 0; i < n; ++i) residual[i] = o.proximal[i] - target_[i];
  const Mat3 A = o.G0.R;
  const Vec3 phi = log_so3(tip_bishop * A.transpose());
  for (int k = 0; k < 3; ++k) residual[n + k] = phi[k];
  if (jacobian == nullptr) return;
  residual_columns(W.newton_columns, tip_bishop, u, jacobian);
}

// d(residual)/d(column) for the first `count` columns of the last pass (from the tip
// orientation `tip_bishop`), column-major with leading dimension n + 3.
void LoadedForwardKinematics::residual_columns(const Columns& cols, const Mat3& tip_bishop, int count,
                                               double* out) const {
  const int n = robot_->num_tubes(), u = n + 3;
  const PassOutput& o = work_->out;
  const Mat3 A = o.G0.R;
  const Vec3 phi = log_so3(tip_bishop * A.transpose());
  const Mat3 JR = so3_left_jacobian_inverse(phi) * tip_bishop;
  for (int col = 0; col < count; ++col) {
    for (int i = 0; i < n; ++i) out[col * u + i] = o.dproximal[i][col];
    const Vec3 eta(o.eta0[0][col], o.eta0[1][col], o.eta0[2][col]);
    const Vec3 rot(cols.drot[col][0], cols.drot[col][1], cols.drot[col][2]);
    const Vec3 d = JR * (rot - A.transpose() * eta);
    for (int k = 0; k < 3; ++k) out[col * u + n + k] = d[k];
  }
}

bool LoadedForwardKinematics::newton(const TipWrench& load, double* psi, Mat3& tip_bishop,
                                     int max_iterations, const double* start_jacobian) {
  if (max_iterations < 0) max_iterations = settings_.max_iterations;
  const int n = robot_->num_tubes(), u = n + 3;
  double r[kMaxUnknowns], jac[kMaxUnknowns * kMaxUnknowns];
  double rt[kMaxUnknowns], jt[kMaxUnknowns * kMaxUnknowns], trial[kMaxTubes];
  // jac is the derivative at psi (a pass with the variational equations), or a
  // Broyden update of one: near the solution a trial is a pass without them, about a
  // third of the cost, and the Jacobian follows by the secant update while the
  // residual contracts fast enough.
  bool exact = true;
  // The derivative at psi, and the residual there into `res`.
  auto derivative_here = [&](double* res) {
    evaluate(psi, tip_bishop, load, res, jac);
    exact = true;
  };
  if (out_of_passes()) {  // not even the first pass: the budget is spent
    work_->out_at_solution = false;
    last_.residual = std::numeric_limits<double>::infinity();
    return false;
  }
  if (start_jacobian != nullptr) {
    // A nearby solution's Jacobian: a plain pass for the residual, and if it is small
    // enough, the steps from that Jacobian (updated by Broyden's formula).
    evaluate(psi, tip_bishop, load, r, nullptr);
    if (all_finite(r, u) && max_abs(r, u) < kKeptJacobianResidual) {
      for (int i = 0; i < u * u; ++i) jac[i] = start_jacobian[i];
      exact = false;
    } else if (!out_of_passes()) {
      derivative_here(r);  // too far from that solution for its Jacobian
    }
  } else {
    derivative_here(r);
  }
  double rnorm = norm2(r, u);
  bool converged = false;
  for (int it = 0;; ++it) {
    if (max_abs(r, u) < settings_.tolerance) {
      converged = true;
      break;
    }
    if (it >= max_iterations || out_of_passes()) break;
    UnknownMatrix a(u, u);
    for (int c = 0; c < u; ++c)
      for (int i = 0; i < u; ++i) a(i, c) = jac[c * u + i];
    UnknownVector rhs(u);
    for (int i = 0; i < u; ++i) rhs[i] = -r[i];
    const Eigen::FullPivLU<UnknownMatrix> lu(a);
    UnknownVector step = lu.isInvertible() ? UnknownVector(lu.solve(rhs)) : UnknownVector();
    if (!lu.isInvertible() || !step.allFinite()) {
      if (exact) break;
      derivative_here(r);  // the update went singular
      continue;
    }
    // At most 1.5 rad per unknown per step: beyond that the linear model is not
    // to be trusted; backtracking then keeps |r| decreasing.
    const double big = step.cwiseAbs().maxCoeff();
    if (big > 1.5) step *= 1.5 / big;
    // With an updated (not exact) Jacobian the trial is a plain pass too: that is the
    // secant range, or a warm start from a kept Jacobian.
    const bool secant = !exact || max_abs(r, u) < kSecantResidual;
    // A trial likely to converge also measures the strain: the final pass is then saved.
    const bool last = secant && max_abs(r, u) < kLastTrialResidual && strain_known_;
    bool accepted = false;
    double t = 1.0;
    Mat3 trial_bishop;
    for (int ls = 0; ls < 12 && !accepted && !out_of_passes(); ++ls, t *= 0.5) {
      for (int i = 0; i < n; ++i) trial[i] = psi[i] + t * step[i];
      trial_bishop = tip_bishop * exp_se3(t * Vec3(step[n], step[n + 1], step[n + 2]),
                                          Vec3::Zero()).R;
      evaluate(trial, trial_bishop, load, rt, secant ? nullptr : jt, last);
      const double tn = norm2(rt, u);
      if (std::isfinite(tn) && tn < rnorm) {
        accepted = true;
        for (int i = 0; i < n; ++i) psi[i] = trial[i];
        tip_bishop = trial_bishop;
        if (!secant) {
          for (int i = 0; i < u * u; ++i) jac[i] = jt[i];
          exact = true;
        } else if (max_abs(rt, u) >= settings_.tolerance) {
          if (tn > kSecantContraction * rnorm) {
            derivative_here(rt);  // slow progress (its pass gives the residual too)
          } else {
            // Broyden: jac += (dr - jac ds) ds^T / (ds^T ds), ds the step taken.
            double ds[kMaxUnknowns], ss = 0.0;
            for (int i = 0; i < u; ++i) {
              ds[i] = t * step[i];
              ss += ds[i] * ds[i];
            }
            for (int i = 0; i < u; ++i) {
              double pred = 0.0;
              for (int c = 0; c < u; ++c) pred += jac[c * u + i] * ds[c];
              const double miss = (rt[i] - r[i] - pred) / ss;
              for (int c = 0; c < u; ++c) jac[c * u + i] += miss * ds[c];
            }
            exact = false;
          }
        }
        rnorm = norm2(rt, u);
        for (int i = 0; i < u; ++i) r[i] = rt[i];
      } else if (!exact) {
        break;  // the update misled the step: the derivative here, then the step again
      }
    }
    ++last_.iterations;
    if (!accepted) {
      if (exact) break;
      derivative_here(r);
      rnorm = norm2(r, u);
    }
  }
  last_.residual = max_abs(r, u);
  // The last pass was at the converged point unless a Jacobian pass came after it.
  work_->out_at_solution = converged;
  last_.newton_size = converged ? u : 0;
  if (converged)
    for (int i = 0; i < u * u; ++i) last_.newton_jacobian[i] = jac[i];
  return converged;
}

const LoadedFKResult& LoadedForwardKinematics::solve(const double* q, const TipWrench& load,
                                                     const LoadedFKResult* start) {
  const Robot& rb = *robot_;
  const int n = rb.num_tubes();
  const std::string problem = rb.check_joints(q, rb.num_joints(), /*enforce_limits=*/false);
  if (!problem.empty()) throw InputError(problem);
  if (!load.force.allFinite() || !load.moment.allFinite())
    throw InputError("the tip force and moment must be finite");
  if (!load.is_zero() && rb.description().relative_stiffness) throw_relative(rb);
  if (!load.is_zero()) check_load_scale(rb, load, scale_ei_, scale_length_);
  // The start may be last_ itself: take what it says before overwriting.
  bool warm = start != nullptr && start->converged;
  double twist[kMaxTubes] = {};
  Mat3 bishop = Mat3::Identity();
  double start_theta1 = 0.0;
  const int u = n + 3;
  double start_jacobian[kMaxUnknowns * kMaxUnknowns];
  bool start_jacobian_known = false;
  if (warm) {
    for (int i = 0; i < n; ++i) twist[i] = start->twist[i];
    bishop = start->tip_bishop;
    start_theta1 = start->theta1;
    warm = bishop.allFinite();
    for (int i = 0; i < n; ++i) warm = warm && std::isfinite(twist[i]);
    start_jacobian_known = start->newton_size == u && all_finite(start->newton_jacobian, u * u);
    if (start_jacobian_known)
      for (int i = 0; i < u * u; ++i) start_jacobian[i] = start->newton_jacobian[i];
  }

  TubePlacement place;
  rb.place(q, place);
  set_offsets(place.offset);
  l1_ = place.l1;
  for (int i = 0; i < n; ++i) target_[i] = std::remainder(place.theta[i], kTwoPi);

  last_.passes = 0;
  last_.steps = 0;
  last_.iterations = 0;
  last_.load_levels = 0;
  last_.converged = false;
  last_.overstrained = false;
  last_.newton_size = 0;
  const TipWrench none;
  bool ok = false;
  // The strain limit applies to loads (the unloaded robot is what its files say).
  const bool limit = strain_known_ && settings_.max_strain > 0.0 && !load.is_zero();
  // The part of the load solved last, and its strain (a solve that ends short of the
  // whole load reports that: the whole load strains more).
  double done = 0.0;
  bool level_known = false;
  double level_strain = 0.0, level_strain_s = 0.0;
  int level_strain_tube = -1;
  if (warm) {
    // Turning tube 1 turns the guess with it (exact for the unloaded robot): the
    // Bishop frame turns by conjugation, every angle shifts by the same amount.
    const double c = std::remainder(target_[0] - std::remainder(start_theta1, kTwoPi), kTwoPi);
    const Mat3 turn = rot_z(c);
    bishop = turn * bishop * turn.transpose();
    for (int i = 0; i < n; ++i) psi_[i] = target_[i] - twist[i];
    if (start_jacobian_known) {
      // The same turn in the Jacobian: the orientation residual turns with it
      // (rows n..n+2 by T), and a rotation update w of the turned frame is T^T w of
      // the start's (columns n..n+2 by T^T).
      double* J = start_jacobian;
      for (int col = 0; col < u; ++col) {
        const Vec3 row = turn * Vec3(J[col * u + n], J[col * u + n + 1], J[col * u + n + 2]);
        for (int k = 0; k < 3; ++k) J[col * u + n + k] = row[k];
      }
      for (int i = 0; i < u; ++i) {
        const Vec3 col = turn * Vec3(J[n * u + i], J[(n + 1) * u + i], J[(n + 2) * u + i]);
        for (int k = 0; k < 3; ++k) J[(n + k) * u + i] = col[k];
      }
    }
    ok = newton(load, psi_, bishop, -1, start_jacobian_known ? start_jacobian : nullptr);
    last_.load_levels = 1;
  }
  if (!ok && coarse_ != nullptr && !load.is_zero() && !out_of_passes()) {
    // Cold, first on the coarse grid; its solution and Newton Jacobian start the
    // fine grid's Newton, which needs only a few plain passes from there. The coarse
    // solve spends this solve's budget (what is left of it).
    coarse_->settings_.max_passes = settings_.max_passes - last_.passes;
    coarse_->settings_.max_steps = settings_.max_steps - last_.steps;
    const LoadedFKResult& c = coarse_->solve(q, load);
    last_.passes += c.passes;
    last_.steps += c.steps;
    if (c.converged && c.newton_size == u) {
      for (int i = 0; i < n; ++i) psi_[i] = target_[i] - c.twist[i];
      bishop = c.tip_bishop;
      ok = newton(load, psi_, bishop, -1, c.newton_jacobian);
      last_.load_levels = c.load_levels;
      done = ok ? 1.0 : 0.0;
    }
  }
  if (!ok && !out_of_passes()) {
    // Cold: the unloaded solution (ForwardKinematics, with its branch search when
    // cold_search is set), or if that fails the untwisted tubes and the tip
    // orientation of their unloaded pass; Newton without load, then the load in levels.
    bool searched = false;
    if (unloaded_ != nullptr) {
      const FKResult& u = unloaded_->solve(q);
      last_.passes += u.passes;
      if (u.converged) {
        // Its twists in this solver's terms: distal angles, and the tip's Bishop frame
        // (the tip tube's material frame turned back by its distal angle).
        for (int i = 0; i < n; ++i) psi_[i] = target_[i] - u.twist[i];
        bishop = u.tip.R * rot_z(-psi_[table_.tip_tube()]);
        searched = true;
      }
    }
    if (!searched) {
      for (int i = 0; i < n; ++i) psi_[i] = target_[i];
      pass(table_, psi_, Mat3::Identity(), none, false, nullptr, work_->out);
      ++last_.passes;
      bishop = work_->out.G0.R;
    }
    // From the unloaded solution the whole load is tried at once: Newton there
    // usually converges as fast as from the zero-load refinement would, whose
    // passes are saved; otherwise the zero-load solution and the load in levels.
    bool direct = false;
    if (searched && !load.is_zero()) {
      double psi0[kMaxTubes];
      for (int i = 0; i < n; ++i) psi0[i] = psi_[i];
      const Mat3 bishop0 = bishop;
      direct = newton(load, psi_, bishop, std::min(kDirectLoadIterations, settings_.max_iterations));
      if (!direct) {
        for (int i = 0; i < n; ++i) psi_[i] = psi0[i];
        bishop = bishop0;
      }
    }
    ok = direct || (!direct_only_ && newton(none, psi_, bishop));
    last_.load_levels = direct ? 1 : 0;
    if (direct) {
      done = 1.0;
    } else if (ok && !load.is_zero()) {
      double step = 1.0;
      double psi_ok[kMaxTubes];
      ok = false;
      while (last_.load_levels < settings_.max_load_levels) {
        const double level = std::min(1.0, done + step);
        TipWrench partial;
        partial.force = level * load.force;
        partial.moment = level * load.moment;
        for (int i = 0; i < n; ++i) psi_ok[i] = psi_[i];
        const Mat3 bishop_ok = bishop;
        ++last_.load_levels;
        if (newton(partial, psi_, bishop)) {
          done = level;
          if (done >= 1.0) {
            ok = true;
            break;
          }
          if (out_of_passes()) break;  // no pass left for its strain: the budget ends the solve
          if (strain_known_) {
            pass(table_, psi_, bishop, partial, false, nullptr, work_->out, nullptr, false, true);
            ++last_.passes;
            level_known = true;
            level_strain = work_->out.max_strain;
            level_strain_s = work_->out.strain_s;
            level_strain_tube = work_->out.strain_tube;
            // A part of the load already strains a tube beyond what it recovers: the
            // whole load strains it further, so the rest of the continuation is not
            // physical (and a load 100 times too large would spend minutes on it).
            if (limit && level_strain > settings_.max_strain) break;
          }
          step = std::min(2.0 * step, 1.0);
        } else {
          for (int i = 0; i < n; ++i) psi_[i] = psi_ok[i];
          bishop = bishop_ok;
          step *= 0.5;
          if (step < 1e-6 || out_of_passes()) break;
        }
      }
    } else if (ok) {
      last_.load_levels = 1;
    }
  }

  // The tip from a final pass at the solution: with no load the unloaded closed
  // forms, so that the unloaded solution is reproduced to rounding.
  const Work& W = *work_;
  if (!(ok && !load.is_zero() && W.out_at_solution && (W.out_strain || !strain_known_))) {
    pass(table_, psi_, bishop, load, load.is_zero(), nullptr, work_->out, nullptr, false, strain_known_ && ok);
    ++last_.passes;
  }
  const PassOutput& o = work_->out;
  last_.converged = ok;
  // The strain of the solution, or of the part of the load solved last.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  last_.load_fraction = ok ? 1.0 : done;
  last_.max_strain = nan;
  last_.strain_s = nan;
  last_.strain_tube = -1;
  if (strain_known_ && ok) {
    last_.max_strain = o.max_strain;
    last_.strain_s = o.strain_s;
    last_.strain_tube = o.strain_tube;
  } else if (level_known) {
    last_.max_strain = level_strain;
    last_.strain_s = level_strain_s;
    last_.strain_tube = level_strain_tube;
  }
  last_.overstrained = limit && last_.max_strain > settings_.max_strain;
  last_.tip.R = o.G0.R * rot_z(psi_[table_.tip_tube()]);
  last_.tip.p = o.G0.p + Vec3(0.0, 0.0, l1_);
  last_.tip_bishop = bishop;
  last_.base_moment = o.moment0;
  last_.theta1 = q[0];
  last_.load = load;
  // A non-finite tip is never a solution, whatever the residual says.
  if (!(last_.tip.p.allFinite() && last_.tip.R.allFinite() && std::isfinite(last_.residual)))
    last_.converged = false;
  for (int i = 0; i < n; ++i) {
    last_.twist[i] = o.proximal[i] - psi_[i];
    last_.distal_angle[i] = q[i] - last_.twist[i];
  }
  return last_;
}

// The implicit-function theorem's system at the last pass: the residual's
// derivative per column (its first n + 3 columns, psi and the tip rotation,
// factored) and the direct change of the tip per column.
struct LoadedForwardKinematics::Implicit {
  ParamMatrix dres;
  Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, L> dtip;
  Eigen::PartialPivLU<UnknownMatrix> lu;
};

void LoadedForwardKinematics::implicit_system(const Columns& cols, Implicit& sys) const {
  const int u = robot_->num_tubes() + 3;
  const PassOutput& o = work_->out;
  const Mat3 A = o.G0.R;
  sys.dres.resize(u, cols.count);
  residual_columns(cols, last_.tip_bishop, cols.count, sys.dres.data());  // leading dimension u
  // Tip change for every column: position eta_w x p + eta_v, rotation
  // eta_w + t dpsi_tip (the material frame is the Bishop frame turned by psi_tip).
  const int tip = table_.tip_tube();
  const Vec3 p = o.G0.p, t = A.col(2);
  sys.dtip.resize(6, cols.count);
  for (int col = 0; col < cols.count; ++col) {
    const Vec3 ew(o.eta0[0][col], o.eta0[1][col], o.eta0[2][col]);
    const Vec3 ev(o.eta0[3][col], o.eta0[4][col], o.eta0[5][col]);
    sys.dtip.block<3, 1>(0, col) = ew.cross(p) + ev;
    sys.dtip.block<3, 1>(3, col) = ew + t * cols.dpsi[col][tip];
  }
  sys.lu.compute(sys.dres.leftCols(u));
}

// Total derivatives of the tip for the parameter columns [first, first + count) of
// the last pass (whose first n + 3 columns are psi and the tip rotation), by the
// implicit-function theorem: dtip/dp = e - dtip_x J_x^-1 b, with b = dr/dp and e
// the direct tip derivative: emit(k, dtip/dp_k, total) for each, after one call
// emit(-1, 0, total) through which the caller can solve for its own b and e.
template <class Emit>
void LoadedForwardKinematics::implicit(const Columns& cols, int first, int count, Emit emit) {
  const int u = robot_->num_tubes() + 3;
  Implicit sys;
  implicit_system(cols, sys);
  auto total = [&](const UnknownVector& b, const Eigen::Matrix<double, 6, 1>& direct) {
    const UnknownVector x = sys.lu.solve(b);
    return Eigen::Matrix<double, 6, 1>(direct - sys.dtip.leftCols(u) * x);
  };
  emit(-1, Eigen::Matrix<double, 6, 1>::Zero(), total);  // for derivatives of the caller's own
  for (int k = 0; k < count; ++k) {
    const int col = first + k;
    emit(k, total(sys.dres.col(col), sys.dtip.col(col)), total);
  }
}

// The translation columns of a derivative pass, from column `first` (after psi and
// the tip rotation): the tube offsets each translation moves, from place(), which
// is affine in q; and d(l1)/dq of each translation into dl1.
void LoadedForwardKinematics::joint_columns(Columns& cols, int first, double* dl1) const {
  const Robot& rb = *robot_;
  const int n = rb.num_tubes(), nj = rb.num_joints(), nt = nj - n;
  double q0[kMaxJoints] = {}, q1[kMaxJoints] = {};
  TubePlacement p0, p1;
  rb.place(q0, p0);
  for (int j = 0; j < nj; ++j) dl1[j] = 0.0;
  for (int t = 0; t < nt; ++t) {
    for (int j = 0; j < nj; ++j) q1[j] = 0.0;
    q1[n + t] = 1.0;
    rb.place(q1, p1);
    dl1[n + t] = p1.l1 - p0.l1;
    for (int i = 0; i < n; ++i) {
      cols.doffset[first + t][i] = p1.offset[i] - p0.offset[i];
      cols.offsets |= cols.doffset[first + t][i] != 0.0;
    }
  }
}

// The tip's joint Jacobian from the joint columns (from `first`) of the last pass.
void LoadedForwardKinematics::emit_joint_jacobian(const Columns& cols, int first, const double* dl1,
                                                  LoadedDerivatives& d) {
  const int n = robot_->num_tubes(), u = n + 3, nj = robot_->num_joints();
  implicit(cols, first, nj - n, [&](int k, Eigen::Matrix<double, 6, 1> c, auto& total) {
    if (k < 0) {
      // Joint rotations enter only the residual: theta_i(d_i) - q_i.
      for (int j = 0; j < n; ++j) {
        UnknownVector b = UnknownVector::Zero(u);
        b[j] = -1.0;
        const Eigen::Matrix<double, 6, 1> cr = total(b, Eigen::Matrix<double, 6, 1>::Zero());
        for (int r = 0; r < 6; ++r) d.joint_jacobian[r * nj + j] = cr[r];
      }
      return;
    }
    c[2] += dl1[n + k];  // l_1 without a front plate translates the tip along z
    for (int r = 0; r < 6; ++r) d.joint_jacobian[r * nj + n + k] = c[r];
  });
}

void LoadedForwardKinematics::derivatives(unsigned what, LoadedDerivatives& d) {
  if (!built_) throw std::logic_error("LoadedForwardKinematics::derivatives before solve");
  const Robot& rb = *robot_;
  if ((what & kCompliance) && rb.description().relative_stiffness) throw_relative(rb);
  const int n = rb.num_tubes(), u = n + 3, nj = rb.num_joints();
  const int nt = nj - n;
  Work& W = *work_;
  Columns& cols = W.derivative_columns;
  const bool want_joints = what & kJointJacobian, want_compliance = what & kCompliance;
  const int c_load = u, c_trans = u + (want_compliance ? 6 : 0);
  cols.clear(c_trans + (want_joints ? nt : 0));
  for (int i = 0; i < n; ++i) cols.dpsi[i][i] = 1.0;
  for (int j = 0; j < 3; ++j) cols.drot[n + j][j] = 1.0;
  if (want_compliance)
    for (int j = 0; j < 3; ++j) {
      cols.dforce[c_load + j][j] = 1.0;
      cols.dmoment[c_load + 3 + j][j] = 1.0;
    }
  double dl1[kMaxJoints] = {};
  if (want_joints) joint_columns(cols, c_trans, dl1);
  pass(table_, psi_, last_.tip_bishop, last_.load, false, &cols, W.out, nullptr,
       what & kStability);
  // The exact Newton Jacobian at the solution, for the next warm start (its first u columns).
  if (last_.converged) {
    residual_columns(cols, last_.tip_bishop, u, last_.newton_jacobian);
    last_.newton_size = u;
  }
  d.stability = W.out.stability;
  d.stability_s = W.out.stability_s;
  d.base_determinant = W.out.base_det;
  if (want_compliance)
    implicit(cols, c_load, 6, [&](int k, const Eigen::Matrix<double, 6, 1>& c, auto&) {
      if (k >= 0)
        for (int r = 0; r < 6; ++r) d.compliance[r * 6 + k] = c[r];
    });
  if (want_joints) emit_joint_jacobian(cols, c_trans, dl1, d);
}

void LoadedForwardKinematics::backbone_jacobians(const double* s, int count, double* jacobian,
                                                 LoadedDerivatives* tip) {
  if (!built_) throw std::logic_error("LoadedForwardKinematics::backbone_jacobians before solve");
  if (count < 0 || count > kMaxBackbonePoints)
    throw std::invalid_argument("backbone_jacobians: at most " + std::to_string(kMaxBackbonePoints) +
                                " arc lengths, got " + std::to_string(count));
  const double s_max = table_.s_max(), tol = 1e-12 * (1.0 + s_max);
  for (int k = 0; k < count; ++k)
    if (!(s[k] >= -tol && s[k] <= s_max + tol))
      throw std::invalid_argument("backbone_jacobians: arc length " + detail::format_g(s[k], 10) +
                                  " m is outside [0, " + detail::format_g(s_max, 10) + "] m");
  const Robot& rb = *robot_;
  const int n = rb.num_tubes(), u = n + 3, nj = rb.num_joints(), nt = nj - n;
  Work& W = *work_;
  Columns& cols = W.derivative_columns;
  cols.clear(u + nt);
  for (int i = 0; i < n; ++i) cols.dpsi[i][i] = 1.0;
  for (int j = 0; j < 3; ++j) cols.drot[n + j][j] = 1.0;
  double dl1[kMaxJoints] = {};
  joint_columns(cols, u, dl1);
  // The same pass with a break at every point, where it records G and eta. A point
  // at the tip needs none: G = I there and eta = 0.
  double at[kMaxBackbonePoints];
  for (int k = 0; k < count; ++k) at[k] = std::min(std::max(s[k], 0.0), s_max);
  W.point_table.build(offset_, settings_.integration, at, count);
  W.point_count = count;
  W.point_s = at;
  for (int k = 0; k < count; ++k) {
    W.point_found[k] = at[k] >= s_max - tol;
    W.point_G[k] = Transform{};
    for (int r = 0; r < 6; ++r)
      for (int col = 0; col < L; ++col) W.point_eta[k][r][col] = 0.0;
  }
  pass(W.point_table, psi_, last_.tip_bishop, last_.load, false, &cols, W.out);
  W.point_count = 0;
  for (int k = 0; k < count; ++k)
    if (!W.point_found[k]) throw std::logic_error("backbone_jacobians: a point's break was not passed");
  Implicit sys;
  implicit_system(cols, sys);
  // The unknowns' change per joint: x_j = J_x^-1 b_j (b_j: the residual's change;
  // a joint rotation enters only the residual theta_i(d_i) - q_i).
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxTubes + 3, kMaxJoints> x(u, nj);
  for (int j = 0; j < nj; ++j) {
    UnknownVector b = UnknownVector::Zero(u);
    if (j < n)
      b[j] = -1.0;
    else
      b = sys.dres.col(u + j - n);
    x.col(j) = sys.lu.solve(b);
  }
  const PassOutput& o = W.out;
  for (int k = 0; k < count; ++k) {
    // g(s) = G0 G(s)^-1; its left variation per column is eta0 - Ad_g eta(s), and
    // the point moves by zeta_w x p + zeta_v.
    const Transform g = o.G0 * W.point_G[k].inverse();
    Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, L> dp(3, cols.count);
    for (int col = 0; col < cols.count; ++col) {
      const Vec3 ew(W.point_eta[k][0][col], W.point_eta[k][1][col], W.point_eta[k][2][col]);
      const Vec3 ev(W.point_eta[k][3][col], W.point_eta[k][4][col], W.point_eta[k][5][col]);
      const Vec3 Rw = g.R * ew;
      const Vec3 zw = Vec3(o.eta0[0][col], o.eta0[1][col], o.eta0[2][col]) - Rw;
      const Vec3 zv = Vec3(o.eta0[3][col], o.eta0[4][col], o.eta0[5][col]) - (g.R * ev + g.p.cross(Rw));
      dp.col(col) = zw.cross(g.p) + zv;
    }
    double* J = jacobian + 3 * nj * k;
    for (int j = 0; j < nj; ++j) {
      Vec3 d = -(dp.leftCols(u) * x.col(j));
      if (j >= n) {
        d += dp.col(u + j - n);
        d[2] += dl1[j];  // l_1 without a front plate translates the robot along z
      }
      for (int r = 0; r < 3; ++r) J[r * nj + j] = d[r];
    }
  }
  if (tip != nullptr) emit_joint_jacobian(cols, u, dl1, *tip);
}

void LoadedForwardKinematics::adopt_unloaded(const double* q, const double* psi, const Mat3& tip_bishop,
                                             const Transform& tip) {
  const Robot& rb = *robot_;
  const int n = rb.num_tubes();
  TubePlacement place;
  rb.place(q, place);
  set_offsets(place.offset);
  l1_ = place.l1;
  for (int i = 0; i < n; ++i) {
    target_[i] = std::remainder(place.theta[i], kTwoPi);
    psi_[i] = psi[i];
  }
  last_.converged = true;
  last_.overstrained = false;
  last_.max_strain = std::numeric_limits<double>::quiet_NaN();  // not measured here
  last_.strain_tube = -1;
  last_.load_fraction = 1.0;
  last_.iterations = 0;
  last_.passes = 0;
  last_.steps = 0;
  last_.load_levels = 0;
  last_.residual = 0.0;
  last_.tip = tip;
  last_.tip_bishop = tip_bishop;
  last_.load = TipWrench{};
  last_.theta1 = q[0];
  last_.newton_size = 0;
}

void LoadedForwardKinematics::parameter_derivatives(const SectionChange* directions, int count,
                                                    double* dtip) {
  if (!built_) throw std::logic_error("LoadedForwardKinematics::parameter_derivatives before solve");
  if (count < 0) throw InputError("parameter_derivatives: negative count");
  const int n = robot_->num_tubes(), u = n + 3;
  const int sections = work_->section_base[n];
  Columns& cols = work_->derivative_columns;
  const int per_pass = L - u;
  for (int first = 0; first < count; first += per_pass) {
    const int chunk = std::min(per_pass, count - first);
    cols.clear(u + chunk);
    for (int i = 0; i < n; ++i) cols.dpsi[i][i] = 1.0;
    for (int j = 0; j < 3; ++j) cols.drot[n + j][j] = 1.0;
    for (int k = 0; k < chunk; ++k) cols.dsection[u + k] = directions + (first + k) * sections;
    cols.sections = true;
    pass(table_, psi_, last_.tip_bishop, last_.load, false, &cols, work_->out);
    implicit(cols, u, chunk, [&](int k, const Eigen::Matrix<double, 6, 1>& c, auto&) {
      if (k >= 0)
        for (int r = 0; r < 6; ++r) dtip[r * count + first + k] = c[r];
    });
  }
}

std::vector<BackboneFrame> LoadedForwardKinematics::shape(const std::vector<double>& s) {
  if (!built_) throw std::logic_error("LoadedForwardKinematics::shape before solve");
  const Robot& robot = *robot_;
  const std::vector<double> at = detail::shape_arc_lengths(s, table_.s_max());
  SegmentTable table(robot);
  table.build(offset_, settings_.integration, at.data(), static_cast<int>(at.size()));
  detail::ShapeCollector collector(robot.num_tubes());
  PassOutput out;
  pass(table, psi_, last_.tip_bishop, last_.load, last_.load.is_zero(), nullptr, out, &collector);
  Transform base;
  base.p = Vec3(0.0, 0.0, l1_);
  return collector.frames(robot, offset_, at, base * out.G0, Transform{}, 0.0);
}

}  // namespace ctrkit
