#include "ctrkit/inverse_kinematics.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>

#include "ctrkit/forward_kinematics.hpp"
#include "detail/levenberg_marquardt.hpp"

namespace ctrkit {
namespace {

using Clock = std::chrono::steady_clock;

class SteadyClock final : public IKClock {
 public:
  double now_us() override {
    return std::chrono::duration<double, std::micro>(Clock::now().time_since_epoch()).count();
  }
};

// The LM core's Problem (detail/levenberg_marquardt.hpp) for an evaluator
// f(x, pt, jpt) that gives the tip (p, t) at x and its exact Jacobian (6 x nj) at
// once: the real-time model (analytic) or ExactRefinement's tip passes (forward
// differences). The box bounds, and the robot's coupled limits as rows on the step
// (they involve translation joints only, which both IKs' unknowns keep as they are).
template <class F>
struct JointEvaluator {
  F& f;
  int nj, nrot;
  const double* lo;
  const double* hi;
  const std::vector<CoupledConstraint>* coupled;
  double pt[2][6];
  double jpt[2][6 * kMaxJoints];
  // Rows a . q >= b beyond the box and the coupled limits (a mapped model's domain), or none.
  int num_rows;
  const double (*row_a)[kMaxJoints];
  const double* row_b;
  int num_joints() const { return nj; }
  int num_rotations() const { return nrot; }
  const double* lower() const { return lo; }
  const double* upper() const { return hi; }
  void add_rows(SmallQP& qp, const double* x) const {
    detail::add_coupled_rows(qp, *coupled, x);
    for (int k = 0; k < num_rows; ++k) {
      double v = 0.0;
      for (int j = 0; j < nj; ++j) v += row_a[k][j] * x[j];
      qp.add_row(row_a[k], row_b[k] - v + 1e-13);
    }
  }
  bool evaluate(const double* x, int slot, int /*from*/) {
    f(x, pt[slot], jpt[slot]);
    return true;  // a non-finite value is refused by the core (its cost is not finite)
  }
  bool acceptable(int) const { return true; }
  bool differentiate(int) { return true; }
  const double* value(int slot) const { return pt[slot]; }
  const double* jacobian(int slot) const { return jpt[slot]; }
  bool has_jacobian(int) const { return true; }
  bool exact_jacobian(int) const { return true; }
  double secant_update(int, int) { return 0.0; }
};

// LM from res.q (clamped into the box) on evaluator f, within the settings' step
// budget (max_iterations accepted steps) and time budget from start_us.
template <class F>
void levenberg_marquardt(F&& f, const Robot& robot, const double* lo, const double* hi, const Vec3& pd,
                         const Vec3& td, double gamma, const IKSettings& s, IKResult& res, IKClock* clock,
                         double start_us, int num_rows = 0, const double (*row_a)[kMaxJoints] = nullptr,
                         const double* row_b = nullptr) {
  const int nj = robot.num_joints(), nrot = robot.num_tubes();
  JointEvaluator<F> problem{f, nj, nrot, lo, hi, &robot.coupled_constraints(), {}, {}, num_rows, row_a, row_b};
  double x[kMaxJoints];
  if (!robot.coupled_constraints().empty()) {
    // A seed outside the coupled limits (a user's, or a fitted model's home) is moved
    // inside first: the steps' rows keep a feasible point feasible, and a seed that
    // already meets the tolerance would otherwise be returned as it is. Translations
    // only: the rotation unknowns may be distal angles (ExactRefinement).
    double z[kMaxJoints];
    for (int j = 0; j < nj; ++j) z[j] = res.q[j];
    robot.project_joints(z);
    for (int j = nrot; j < nj; ++j) res.q[j] = z[j];
  }
  for (int j = 0; j < nj; ++j) x[j] = std::min(std::max(res.q[j], lo[j]), hi[j]);
  res.iterations = 0;
  problem.evaluate(x, 0, 0);
  ++res.evaluations;
  detail::LMBudget budget;
  budget.max_iterations = s.max_iterations;
  budget.max_microseconds = s.max_microseconds;
  budget.clock = clock;
  budget.start_us = start_us;
  int cur = 0;
  detail::levenberg_marquardt(problem, s, budget, pd, td, gamma, /*secant=*/false, /*refresh=*/false, x, res, cur);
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
  if (m.mapped()) return;  // the domain is a box in u: rows (domain_rows), not bounds
  for (size_t t = 0; t < m.free_joints().size(); ++t) {
    if (!(m.free_relative()[t] || m.base_joint() < 0)) continue;
    const int j = m.free_joints()[t];
    lo[j] = std::max(lo[j], m.domain_lower()[t]);
    hi[j] = std::min(hi[j], m.domain_upper()[t]);
    if (lo[j] > hi[j]) lo[j] = hi[j] = 0.5 * (m.domain_lower()[t] + m.domain_upper()[t]);
  }
}

// A mapped model's domain as rows a . q >= b: u_k = sum_t A_kt (d_t - d0_t) with
// d_t = q_j (relative to tube 1, or no rigid base translation) or q_j - l_1. A face
// that a joint bound or a coupled limit already gives (niti6: all of them) is left
// out, and the rows stop where the step's QP has no room (kMaxQPRows): the loop's
// in_domain check still refuses an answer outside.
template <class Rows>
void domain_rows(const TipModel& m, const double* lo, const double* hi, Rows& rows) {
  rows.count = 0;
  if (!m.mapped()) return;
  const Robot& r = m.robot();
  const int nt = m.num_translations(), nj = r.num_joints();
  const auto& a = m.translation_matrix();
  const auto& d0 = m.translation_origin();
  int room = kMaxQPRows - 2 * nj - static_cast<int>(r.coupled_constraints().size());
  for (int k = 0; k < nt; ++k) {
    double coef[kMaxJoints] = {};
    double offset = 0.0;  // u_k = coef . q + offset
    for (int t = 0; t < nt; ++t) {
      const double akt = a[static_cast<size_t>(k * nt + t)];
      coef[m.free_joints()[static_cast<size_t>(t)]] += akt;
      if (!m.free_relative()[static_cast<size_t>(t)] && m.base_joint() >= 0) coef[m.base_joint()] -= akt;
      offset -= akt * d0[static_cast<size_t>(t)];
    }
    for (int sign : {+1, -1}) {
      double row[kMaxJoints] = {};
      for (int j = 0; j < nj; ++j) row[j] = sign * coef[j];
      const double bound = (sign > 0 ? m.domain_lower()[static_cast<size_t>(k)]
                                     : -m.domain_upper()[static_cast<size_t>(k)]) - sign * offset;
      // Implied by a joint bound (one joint, coefficient +-1)?
      int nz = 0, at = -1;
      for (int j = 0; j < nj; ++j)
        if (row[j] != 0.0) ++nz, at = j;
      bool implied = nz == 1 && ((row[at] == 1.0 && lo[at] >= bound - 1e-12) ||
                                 (row[at] == -1.0 && -hi[at] >= bound - 1e-12));
      // Or by a coupled limit with the same row?
      for (const CoupledConstraint& c : r.coupled_constraints()) {
        double cr[kMaxJoints] = {};
        for (int t = 0; t < c.count; ++t) cr[c.joint[t]] += c.coef[t];
        bool same = true;
        for (int j = 0; j < nj; ++j) same = same && std::fabs(cr[j] - row[j]) < 1e-12;
        implied = implied || (same && c.bound >= bound - 1e-12);
      }
      if (implied) continue;
      if (room <= 0) return;
      for (int j = 0; j < kMaxJoints; ++j) rows.a[rows.count][j] = row[j];
      rows.b[rows.count] = bound;
      ++rows.count;
      --room;
    }
  }
}

void validate(const IKSettings& s) {
  if (!(s.gamma >= 0.0 && std::isfinite(s.gamma))) throw InputError("IK gamma must be >= 0");
  if (!(s.position_tolerance > 0.0) || !(s.angle_tolerance > 0.0))
    throw InputError("IK tolerances must be > 0");
  if (s.max_iterations < 0 || s.max_iterations > 100000)
    throw InputError("IK max_iterations must be in [0, 100000]");
  if (!(s.max_microseconds >= 0.0)) throw InputError("IK max_microseconds must be >= 0");
  if (!(s.initial_damping > 0.0 && s.initial_damping < 1e6))
    throw InputError("IK initial_damping must be in (0, 1e6)");
}

}  // namespace

IKClock& steady_ik_clock() {
  static SteadyClock clock;
  return clock;
}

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
    : eval_(model), settings_(settings), gamma_(detail::ik_gamma(settings, model.robot())), clock_(&steady_ik_clock()) {
  validate(settings_);
  if (model.robot().num_joints() > kMaxJoints) throw InputError("too many joints for the IK");
  model_bounds(model, lo_, hi_);
  domain_rows(model, lo_, hi_, rows_);
}

const IKResult& InverseKinematics::solve(const Vec3& position, const Vec3& tangent, const double* seed) {
  const double start = clock_->now_us();
  const Robot& robot = eval_.model().robot();
  Vec3 td;
  if (detail::prepare_ik_request(robot, position, tangent, seed, td, result_)) {
    auto f = [this](const double* q, double* pt, double* jpt) { eval_.joints(q, pt, jpt); };
    levenberg_marquardt(f, robot, lo_, hi_, position, td, gamma_, settings_, result_, clock_, start, rows_.count,
                        rows_.a, rows_.b);
  }
  result_.microseconds = detail::elapsed_us(clock_, start);
  return result_;
}

const IKResult& InverseKinematics::solve_cold(const Vec3& position, const Vec3& tangent,
                                             const double* home) {
  const double start = clock_->now_us();
  const Robot& robot = eval_.model().robot();
  const int n = robot.num_tubes(), nj = robot.num_joints();
  Vec3 td;
  if (!detail::prepare_ik_request(robot, position, tangent, home, td, result_)) return result_;
  const double* lo = lo_;
  const double* hi = hi_;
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
    levenberg_marquardt(f, robot, lo, hi, position, td, gamma_, s, trial, clock_, start, rows_.count, rows_.a,
                        rows_.b);
    used += trial.iterations;
    evaluations += trial.evaluations;
    stalled = stalled || trial.status == IKStatus::kUnreachable;
    const double score = trial.position_error + gamma_ * trial.angle_error;
    if (best.status == IKStatus::kInvalid || score < best.position_error + gamma_ * best.angle_error) best = trial;
    if (trial.status == IKStatus::kConverged) break;
    if (settings_.max_microseconds > 0 && detail::elapsed_us(clock_, start) > settings_.max_microseconds) break;
  }
  result_ = best;
  result_.iterations = used;
  result_.evaluations = evaluations;
  // Not converged: unreachable if a start ran to a stall (the last start may
  // have been cut short by the shared budget; it proves nothing either way).
  if (result_.status != IKStatus::kConverged)
    result_.status = stalled ? IKStatus::kUnreachable : IKStatus::kBudget;
  result_.microseconds = detail::elapsed_us(clock_, start);
  return result_;
}

ExactRefinement::ExactRefinement(const Robot& robot, IKSettings settings, IntegrationSettings integration)
    : robot_(&robot),
      settings_(settings),
      integration_(integration),
      gamma_(detail::ik_gamma(settings, robot)),
      clock_(&steady_ik_clock()) {
  validate(settings_);
  if (robot.num_joints() > kMaxJoints) throw InputError("too many joints for the IK");
}

const IKResult& ExactRefinement::solve(const Vec3& position, const Vec3& tangent, const double* seed) {
  const double start = clock_->now_us();
  const Robot& robot = *robot_;
  const int n = robot.num_tubes(), nj = robot.num_joints();
  Vec3 td;
  if (!detail::prepare_ik_request(robot, position, tangent, seed, td, result_)) {
    result_.microseconds = detail::elapsed_us(clock_, start);
    return result_;
  }
  // Start: the exact solution at the seed gives the distal angles. One Newton
  // solve from untwisted tubes first (the seed is a model answer, near a solution);
  // only when that is not a stable solution the cold branch search (about 0.3 ms,
  // docs/stability.md) looks for the stable one.
  FKSettings fks;
  fks.integration = integration_;
  fks.cold_search = false;
  ForwardKinematics quick(robot, fks);
  fks.cold_search = true;
  ForwardKinematics searched(robot, fks);
  ForwardKinematics* chosen = &quick;
  if (!quick.solve(seed).stable) {
    searched.solve(seed);
    chosen = &searched;
  }
  const ForwardKinematics& fk = *chosen;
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
  levenberg_marquardt(f, robot, lo, hi, position, td, gamma_, tight, result_, clock_, start);
  // Back to joints.
  double pt[6], joints[kMaxJoints];
  tip_at(result_.q, pt, joints);
  // Keep the rotations continuous with the seed: alpha is defined modulo 2 pi.
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  for (int i = 1; i < n; ++i) joints[i] += kTwoPi * std::round((seed[i] - joints[i]) / kTwoPi);
  for (int j = 0; j < nj; ++j) result_.q[j] = joints[j];
  result_.microseconds = detail::elapsed_us(clock_, start);
  return result_;
}

}  // namespace ctrkit
