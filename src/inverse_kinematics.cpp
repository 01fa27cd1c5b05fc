#include "ctrkit/inverse_kinematics.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>

#include "ctrkit/forward_kinematics.hpp"
#include "task_error.hpp"

namespace ctrkit {
namespace {

constexpr double kDefaultGamma = 0.18 / 3.14159265358979323846;  // 180 mm / pi rad

using Clock = std::chrono::steady_clock;

using ik_detail::TaskError;
using ik_detail::cost_of;
using ik_detail::task_error;
using ik_detail::task_jacobian;

bool finite3(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

// Projected Levenberg-Marquardt on an evaluator f(x, pt, jpt) returning the tip
// (p, t) at x and its Jacobian (6 x nj). Box bounds lo/hi (may be infinite).
template <class F>
void levenberg_marquardt(F&& f, int nj, int nrot, const double* lo, const double* hi, const Vec3& pd,
                         const Vec3& td, double gamma, const IKSettings& s, IKResult& res,
                         Clock::time_point start) {
  double x[kMaxJoints], pt[6], jpt[6 * kMaxJoints], jr[6 * kMaxJoints];
  for (int j = 0; j < nj; ++j) x[j] = std::min(std::max(res.q[j], lo[j]), hi[j]);
  f(x, pt, jpt);
  ++res.evaluations;
  TaskError e;
  task_error(pt, pd, td, gamma, e);
  double cost = cost_of(e.r);
  double lambda = s.initial_damping;
  int stalls = 0;
  res.status = IKStatus::kBudget;
  res.iterations = 0;
  while (true) {
    if (e.position_error <= s.position_tolerance && e.angle_error <= s.angle_tolerance) {
      res.status = IKStatus::kConverged;
      break;
    }
    if (res.iterations >= s.max_iterations) break;
    if (s.max_microseconds > 0 &&
        std::chrono::duration<double, std::micro>(Clock::now() - start).count() > s.max_microseconds)
      break;
    task_jacobian(pt, jpt, nj, td, gamma, jr);
    double g[kMaxJoints], h[kMaxJoints][kMaxJoints];
    for (int i = 0; i < nj; ++i) {
      g[i] = 0.0;
      for (int k = 0; k < 6; ++k) g[i] += jr[k * nj + i] * e.r[k];
      for (int j = 0; j <= i; ++j) {
        double v = 0.0;
        for (int k = 0; k < 6; ++k) v += jr[k * nj + i] * jr[k * nj + j];
        h[i][j] = h[j][i] = v;
      }
    }
    // Active set: a variable at a bound whose descent direction points outward stays there.
    bool free[kMaxJoints];
    for (int i = 0; i < nj; ++i)
      free[i] = !((x[i] <= lo[i] && g[i] > 0.0) || (x[i] >= hi[i] && g[i] < 0.0));
    bool accepted = false;
    for (int attempt = 0; attempt < 12 && !accepted; ++attempt) {
      int idx[kMaxJoints], m = 0;
      for (int i = 0; i < nj; ++i)
        if (free[i]) idx[m++] = i;
      if (m == 0) break;
      JointMatrix a(m, m);
      JointVector rhs(m);
      double trace = 0.0;
      for (int u = 0; u < m; ++u) trace += h[idx[u]][idx[u]];
      const double floor = 1e-12 * (trace / m + 1e-300);
      for (int u = 0; u < m; ++u) {
        for (int v = 0; v < m; ++v) a(u, v) = h[idx[u]][idx[v]];
        a(u, u) += lambda * (h[idx[u]][idx[u]] + floor) + floor;
        rhs[u] = -g[idx[u]];
      }
      const Eigen::LLT<JointMatrix> llt(a);
      if (llt.info() != Eigen::Success) {
        lambda *= 10.0;
        continue;
      }
      const JointVector step = llt.solve(rhs);
      // Trust region: scale the whole step so no joint moves more than its limit.
      double shrink = 1.0;
      for (int u = 0; u < m; ++u) {
        const double cap = idx[u] < nrot ? s.max_rotation_step : s.max_translation_step;
        if (std::fabs(step[u]) * shrink > cap) shrink = cap / std::fabs(step[u]);
      }
      double xn[kMaxJoints];
      for (int i = 0; i < nj; ++i) xn[i] = x[i];
      for (int u = 0; u < m; ++u)
        xn[idx[u]] = std::min(std::max(x[idx[u]] + shrink * step[u], lo[idx[u]]), hi[idx[u]]);
      double ptn[6], jptn[6 * kMaxJoints];
      f(xn, ptn, jptn);
      ++res.evaluations;
      TaskError en;
      task_error(ptn, pd, td, gamma, en);
      const double cn = cost_of(en.r);
      if (std::isfinite(cn) && cn < cost) {
        accepted = true;
        // A stalled error (tiny relative gains, step after step) means a local
        // minimum above the tolerance: the target is out of reach from here.
        stalls = (cost - cn) < 1e-3 * cost ? stalls + 1 : 0;
        for (int i = 0; i < nj; ++i) x[i] = xn[i];
        for (int k = 0; k < 6; ++k) pt[k] = ptn[k];
        for (int k = 0; k < 6 * nj; ++k) jpt[k] = jptn[k];
        e = en;
        const double gain = cost - cn;
        cost = cn;
        lambda = std::max(lambda * (gain > 0.25 * cost ? 0.2 : 0.5), 1e-12);
      } else {
        lambda *= 8.0;
      }
    }
    ++res.iterations;
    if (!accepted || stalls >= 3) {
      if (!accepted) --res.iterations;
      res.status = IKStatus::kUnreachable;
      break;
    }
  }
  for (int j = 0; j < nj; ++j) res.q[j] = x[j];
  res.position = Vec3(pt[0], pt[1], pt[2]);
  res.tangent = Vec3(pt[3], pt[4], pt[5]);
  res.position_error = e.position_error;
  res.angle_error = e.angle_error;
}

void joint_bounds(const Robot& r, double* lo, double* hi) {
  const int n = r.num_tubes();
  for (int i = 0; i < n; ++i) {
    lo[i] = r.description().rotations[static_cast<size_t>(i)].lower;
    hi[i] = r.description().rotations[static_cast<size_t>(i)].upper;
  }
  for (size_t j = 0; j < r.description().translations.size(); ++j) {
    lo[n + static_cast<int>(j)] = r.description().translations[j].lower;
    hi[n + static_cast<int>(j)] = r.description().translations[j].upper;
  }
}

// The joint box of the model's IK: the limits, narrowed to the box of translation
// offsets the model was fitted on wherever an offset is a joint itself (relative
// to tube 1, or no rigid base translation), so the model is never used outside it.
void model_bounds(const TipModel& m, double* lo, double* hi) {
  joint_bounds(m.robot(), lo, hi);
  for (size_t t = 0; t < m.free_joints().size(); ++t) {
    if (!(m.free_relative()[t] || m.base_joint() < 0)) continue;
    const int j = m.free_joints()[t];
    lo[j] = std::max(lo[j], m.domain_lower()[t]);
    hi[j] = std::min(hi[j], m.domain_upper()[t]);
    if (lo[j] > hi[j]) lo[j] = hi[j] = 0.5 * (m.domain_lower()[t] + m.domain_upper()[t]);
  }
}

bool prepare(const Robot& robot, const Vec3& pd, const Vec3& td_in, const double* seed, Vec3& td,
             IKResult& res) {
  res = IKResult();
  const int nj = robot.num_joints();
  bool ok = finite3(pd) && finite3(td_in) && td_in.norm() > 1e-9 && seed != nullptr;
  for (int j = 0; ok && j < nj; ++j) ok = std::isfinite(seed[j]) && std::fabs(seed[j]) < 1e6;
  if (!ok) {
    res.status = IKStatus::kInvalid;
    if (seed != nullptr)
      for (int j = 0; j < nj; ++j) res.q[j] = std::isfinite(seed[j]) ? seed[j] : 0.0;
    return false;
  }
  td = td_in.normalized();
  for (int j = 0; j < nj; ++j) res.q[j] = seed[j];
  return true;
}

double choose_gamma(const IKSettings& s, const Robot& r) {
  if (s.gamma > 0.0) return s.gamma;
  if (r.description().ik_gamma > 0.0) return r.description().ik_gamma;
  return kDefaultGamma;
}

void validate(const IKSettings& s) {
  if (!(s.gamma >= 0.0 && std::isfinite(s.gamma))) throw std::invalid_argument("IK gamma must be >= 0");
  if (!(s.position_tolerance > 0.0) || !(s.angle_tolerance > 0.0))
    throw std::invalid_argument("IK tolerances must be > 0");
  if (s.max_iterations < 0 || s.max_iterations > 100000)
    throw std::invalid_argument("IK max_iterations must be in [0, 100000]");
  if (!(s.max_microseconds >= 0.0)) throw std::invalid_argument("IK max_microseconds must be >= 0");
  if (!(s.initial_damping > 0.0 && s.initial_damping < 1e6))
    throw std::invalid_argument("IK initial_damping must be in (0, 1e6)");
}

}  // namespace

const char* to_string(IKStatus s) {
  switch (s) {
    case IKStatus::kConverged: return "converged";
    case IKStatus::kBudget: return "budget";
    case IKStatus::kUnreachable: return "unreachable";
    case IKStatus::kInvalid: return "invalid";
  }
  return "?";
}

InverseKinematics::InverseKinematics(const TipModel& model, IKSettings settings)
    : eval_(model), settings_(settings), gamma_(choose_gamma(settings, model.robot())) {
  validate(settings_);
  if (model.robot().num_joints() > kMaxJoints) throw std::invalid_argument("too many joints for the IK");
}

const IKResult& InverseKinematics::solve(const Vec3& position, const Vec3& tangent, const double* seed) {
  const auto start = Clock::now();
  const Robot& robot = eval_.model().robot();
  Vec3 td;
  if (prepare(robot, position, tangent, seed, td, result_)) {
    double lo[kMaxJoints], hi[kMaxJoints];
    model_bounds(eval_.model(), lo, hi);
    auto f = [this](const double* q, double* pt, double* jpt) { eval_.joints(q, pt, jpt); };
    levenberg_marquardt(f, robot.num_joints(), robot.num_tubes(), lo, hi, position, td, gamma_, settings_,
                        result_, start);
  }
  result_.microseconds = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
  return result_;
}

const IKResult& InverseKinematics::solve_cold(const Vec3& position, const Vec3& tangent,
                                             const double* home) {
  const auto start = Clock::now();
  const Robot& robot = eval_.model().robot();
  const int n = robot.num_tubes(), nj = robot.num_joints();
  Vec3 td;
  if (!prepare(robot, position, tangent, home, td, result_)) return result_;
  double lo[kMaxJoints], hi[kMaxJoints];
  model_bounds(eval_.model(), lo, hi);
  const int budget = settings_.max_iterations;
  IKResult best;
  best.status = IKStatus::kInvalid;
  int used = 0, evaluations = 0;
  bool stalled = false;  // some start ran to a stall (a local minimum above the tolerance)
  // Seeds: the home, then the home with each relative angle (and all) turned by pi.
  const int seeds = std::min(1 << (n - 1), 8);
  for (int k = 0; k < seeds && used < budget; ++k) {
    double seed[kMaxJoints], out[6];
    for (int j = 0; j < nj; ++j) seed[j] = home[j];
    for (int i = 1; i < n; ++i)
      if (k & (1 << (i - 1))) seed[i] += 3.14159265358979323846;
    // Rigid motion (eq. 6): turn about z to the target's azimuth, shift l_1 to its height.
    eval_.joints(seed, out, nullptr);
    ++evaluations;
    const double turn = std::atan2(position.y(), position.x()) - std::atan2(out[1], out[0]);
    if (std::isfinite(turn) && std::hypot(position.x(), position.y()) > 1e-6 && std::hypot(out[0], out[1]) > 1e-6)
      for (int i = 0; i < n; ++i) seed[i] += turn;
    if (robot.base_translation() >= 0) {
      const int b = n + robot.base_translation();
      seed[b] = std::min(std::max(seed[b] + position.z() - out[2], lo[b]), hi[b]);
    }
    IKSettings s = settings_;
    s.max_iterations = budget - used;
    IKResult trial;
    for (int j = 0; j < nj; ++j) trial.q[j] = seed[j];
    auto f = [this](const double* q, double* pt, double* jpt) { eval_.joints(q, pt, jpt); };
    levenberg_marquardt(f, nj, n, lo, hi, position, td, gamma_, s, trial, start);
    used += trial.iterations;
    evaluations += trial.evaluations;
    stalled = stalled || trial.status == IKStatus::kUnreachable;
    const double score = trial.position_error + gamma_ * trial.angle_error;
    if (best.status == IKStatus::kInvalid || score < best.position_error + gamma_ * best.angle_error) best = trial;
    if (trial.status == IKStatus::kConverged) break;
    if (settings_.max_microseconds > 0 &&
        std::chrono::duration<double, std::micro>(Clock::now() - start).count() > settings_.max_microseconds)
      break;
  }
  result_ = best;
  result_.iterations = used;
  result_.evaluations = evaluations;
  // Not converged: unreachable if a start ran to a stall (the last start may
  // have been cut short by the shared budget; it proves nothing either way).
  if (result_.status != IKStatus::kConverged)
    result_.status = stalled ? IKStatus::kUnreachable : IKStatus::kBudget;
  result_.microseconds = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
  return result_;
}

ExactRefinement::ExactRefinement(const Robot& robot, IKSettings settings, IntegrationSettings integration)
    : robot_(&robot), settings_(settings), integration_(integration), gamma_(choose_gamma(settings, robot)) {
  validate(settings_);
  if (robot.num_joints() > kMaxJoints) throw std::invalid_argument("too many joints for the IK");
}

const IKResult& ExactRefinement::solve(const Vec3& position, const Vec3& tangent, const double* seed) {
  const auto start = Clock::now();
  const Robot& robot = *robot_;
  const int n = robot.num_tubes(), nj = robot.num_joints();
  Vec3 td;
  if (!prepare(robot, position, tangent, seed, td, result_)) {
    result_.microseconds = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    return result_;
  }
  // Start: the exact solution at the seed gives the distal angles.
  FKSettings fks;
  fks.integration = integration_;
  ForwardKinematics fk(robot, fks);
  fk.solve(seed);
  // Unknowns y = (theta_1, psi_2..psi_n relative to tube 1, translation joints).
  double y[kMaxJoints], lo[kMaxJoints], hi[kMaxJoints];
  joint_bounds(robot, lo, hi);
  y[0] = seed[0];
  for (int i = 1; i < n; ++i) {
    y[i] = fk.psi()[i];
    lo[i] = -INFINITY;  // distal angles are free; rotation limits are checked on the joints
    hi[i] = INFINITY;
  }
  for (int j = n; j < nj; ++j) y[j] = seed[j];
  TipSolver tips(robot, integration_);
  TipSolution sol;
  // Tip g0 and the joints (theta_i = theta_1 + alpha_i) from y, in one pass.
  auto tip_at = [&](const double* yy, double* pt, double* joints) {
    TubePlacement place;
    double q[kMaxJoints];
    for (int j = 0; j < nj; ++j) q[j] = yy[j];
    robot.place(q, place);
    tips.set_offsets(place.offset);
    double psi[kMaxTubes] = {};
    for (int i = 1; i < n; ++i) psi[i] = yy[i];
    tips.solve(psi, kTipShape, sol);
    const Mat3 R = rot_z(yy[0]);
    const Vec3 p = R * sol.tip.p + Vec3(0, 0, place.l1), t = R * sol.tip.R.col(2);
    for (int k = 0; k < 3; ++k) {
      pt[k] = p[k];
      pt[3 + k] = t[k];
    }
    if (joints != nullptr) {
      joints[0] = yy[0];
      for (int i = 1; i < n; ++i) joints[i] = yy[0] + sol.alpha[i];
      for (int j = n; j < nj; ++j) joints[j] = yy[j];
    }
  };
  // Forward differences: one pass per unknown (the passes cost ~3 us each).
  auto f = [&](const double* yy, double* pt, double* jpt) {
    tip_at(yy, pt, nullptr);
    double shifted[kMaxJoints], ps[6];
    for (int j = 0; j < nj; ++j) shifted[j] = yy[j];
    for (int j = 0; j < nj; ++j) {
      const double h = j < n ? 1e-7 : 1e-8;
      double hj = h;
      if (shifted[j] + hj > hi[j]) hj = -h;  // stay inside the translation limits
      shifted[j] += hj;
      tip_at(shifted, ps, nullptr);
      shifted[j] = yy[j];
      for (int k = 0; k < 6; ++k) jpt[k * nj + j] = (ps[k] - pt[k]) / hj;
    }
    result_.evaluations += nj;
  };
  for (int j = 0; j < nj; ++j) result_.q[j] = y[j];
  IKSettings tight = settings_;
  tight.position_tolerance = settings_.exact_position_tolerance;
  tight.angle_tolerance = settings_.exact_angle_tolerance;
  levenberg_marquardt(f, nj, n, lo, hi, position, td, gamma_, tight, result_, start);
  // Back to joints.
  double pt[6], joints[kMaxJoints];
  tip_at(result_.q, pt, joints);
  // Keep the rotations continuous with the seed: alpha is defined modulo 2 pi.
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  for (int i = 1; i < n; ++i) joints[i] += kTwoPi * std::round((seed[i] - joints[i]) / kTwoPi);
  for (int j = 0; j < nj; ++j) result_.q[j] = joints[j];
  result_.microseconds = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
  return result_;
}

}  // namespace ctrkit
