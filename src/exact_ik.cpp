#include "ctrkit/exact_ik.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "ctrkit/detail/levenberg_marquardt.hpp"

namespace ctrkit {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

FKSettings ExactIK::unloaded_settings(const LoadedFKSettings& s, bool cold_search) {
  FKSettings f;
  f.cold_search = cold_search;
  f.integration = s.integration;
  f.max_iterations = s.max_iterations;
  return f;
}

// One evaluated joint vector: the tip (p, t), the exact solution there (twists:
// the next solve's start; distal angles and tip Bishop frame: for the derivative
// pass), and once differentiated d(p, t)/dq (6 x nj, row-major) and the
// stability measure.
struct ExactIK::Point {
  double q[kMaxJoints] = {};
  double pt[6] = {};
  double twist[kMaxTubes] = {};
  double psi[kMaxTubes] = {};
  Mat3 tip_bishop = Mat3::Identity();
  Transform tip;
  double jpt[6 * kMaxJoints] = {};
  double stability = 0.0;
  bool has_jacobian = false;    // jpt belongs to this point
  bool exact_jacobian = false;  // ... and is the derivative pass's (else a Broyden update of one)
  LoadedDerivatives d;
};

struct ExactIKState::Data {
  ExactIK::Point point;
  bool have_warm = false;
  double stability = 0.0;
  IKResult result;
};

ExactIKState::ExactIKState() : data_(new Data) {}
ExactIKState::~ExactIKState() = default;
ExactIKState::ExactIKState(const ExactIKState& other) : data_(new Data(*other.data_)) {}
ExactIKState& ExactIKState::operator=(const ExactIKState& other) {
  *data_ = *other.data_;
  return *this;
}

void ExactIK::save(ExactIKState& state) const {
  ExactIKState::Data& d = *state.data_;
  d.point = *current_;
  d.have_warm = have_warm_;
  d.stability = stability_;
  d.result = result_;
}

void ExactIK::restore(const ExactIKState& state) {
  const ExactIKState::Data& d = *state.data_;
  *current_ = d.point;
  have_warm_ = d.have_warm;
  stability_ = d.stability;
  result_ = d.result;
}

ExactIK::ExactIK(const Robot& robot, ExactIKSettings settings)
    : robot_(&robot),
      settings_(settings),
      gamma_(detail::ik_gamma(settings, robot)),
      fk_(robot, settings.fk),
      shooting_(robot, unloaded_settings(settings.fk)),
      tracking_(robot, unloaded_settings(settings.fk, false)),
      current_(new Point),
      trial_(new Point),
      clock_(&steady_ik_clock()) {
  const ExactIKSettings& s = settings_;
  if (!(s.gamma >= 0.0 && std::isfinite(s.gamma))) throw std::invalid_argument("exact IK gamma must be >= 0");
  if (!(s.position_tolerance > 0.0) || !(s.angle_tolerance > 0.0))
    throw std::invalid_argument("exact IK tolerances must be > 0");
  if (s.max_evaluations < 1 || s.max_evaluations > 100000)
    throw std::invalid_argument("exact IK max_evaluations must be in [1, 100000]");
  if (!(s.max_microseconds >= 0.0)) throw std::invalid_argument("exact IK max_microseconds must be >= 0");
  if (!(s.initial_damping > 0.0 && s.initial_damping < 1e6))
    throw std::invalid_argument("exact IK initial_damping must be in (0, 1e6)");
  if (!(s.max_rotation_step > 0.0 && s.max_translation_step > 0.0))
    throw std::invalid_argument("exact IK step limits must be > 0");
  if (robot.num_joints() > kMaxJoints) throw std::invalid_argument("too many joints for the exact IK");
  const int n = robot.num_tubes();
  for (int i = 0; i < n; ++i) {
    lo_[i] = robot.description().rotations[static_cast<size_t>(i)].lower;
    hi_[i] = robot.description().rotations[static_cast<size_t>(i)].upper;
  }
  for (size_t j = 0; j < robot.description().translations.size(); ++j) {
    lo_[n + static_cast<int>(j)] = robot.description().translations[j].lower;
    hi_[n + static_cast<int>(j)] = robot.description().translations[j].upper;
  }
}

ExactIK::~ExactIK() = default;

void ExactIK::set_budget(int max_evaluations, double max_microseconds) {
  settings_.max_evaluations = std::min(std::max(max_evaluations, 1), 100000);
  settings_.max_microseconds = std::max(max_microseconds, 0.0);
}

const double* ExactIK::current_twist() const { return have_warm_ ? current_->twist : nullptr; }

bool ExactIK::warm_start(const double* q, const double* twist) {
  double x[kMaxJoints];
  for (int j = 0; j < robot_->num_joints(); ++j) x[j] = q[j];
  robot_->project_joints(x);
  have_warm_ = twist != nullptr && evaluate(x, *current_, twist);
  return have_warm_;
}

bool ExactIK::evaluate(const double* q, Point& out, const double* twist_guess) {
  const Robot& robot = *robot_;
  const int n = robot.num_tubes(), nj = robot.num_joints();
  for (int j = 0; j < nj; ++j) out.q[j] = q[j];
  out.has_jacobian = out.exact_jacobian = false;
  // From a previous solution: Newton on its branch only (a failure rejects the
  // point; the branch search of a cold start costs about 0.3 ms and may land on
  // another branch, which a step must never do).
  ForwardKinematics& fk = twist_guess != nullptr ? tracking_ : shooting_;
  const FKResult& r = fk.solve(q, twist_guess);
  if (!r.converged) return false;
  const Vec3 p = r.tip.p, t = r.tip.R.col(2);
  for (int k = 0; k < 3; ++k) {
    out.pt[k] = p[k];
    out.pt[3 + k] = t[k];
  }
  // The same solution in the loaded solver's terms: distal angles from the tip's
  // Bishop frame (the reduced ones turned by the rigid rotation c), and that frame.
  const double c = r.rotation;
  for (int i = 0; i < n; ++i) {
    out.twist[i] = r.twist[i];
    out.psi[i] = fk.psi()[i] + c;
  }
  out.tip = r.tip;
  out.tip_bishop = r.tip.R * rot_z(-out.psi[fk.tip_solver().segments().tip_tube()]);
  out.stability = stability_of(r);
  return true;
}

bool ExactIK::differentiate(Point& out) {
  const int nj = robot_->num_joints();
  fk_.adopt_unloaded(out.q, out.psi, out.tip_bishop, out.tip);
  const bool stab = !std::isnan(settings_.min_stability);
  fk_.derivatives(kJointJacobian, out.d);
  const Vec3 t(out.pt[3], out.pt[4], out.pt[5]);
  // Rows: position from the displacement rows; tangent dt = omega x t.
  const double* J = out.d.joint_jacobian;
  bool finite = true;
  for (int j = 0; j < nj; ++j) {
    const Vec3 w(J[3 * nj + j], J[4 * nj + j], J[5 * nj + j]);
    const Vec3 dt = w.cross(t);
    for (int k = 0; k < 3; ++k) {
      out.jpt[k * nj + j] = J[k * nj + j];
      out.jpt[(3 + k) * nj + j] = dt[k];
    }
  }
  for (int k = 0; k < 6 * nj; ++k) finite = finite && std::isfinite(out.jpt[k]);
  out.has_jacobian = out.exact_jacobian = finite;
  return finite && (!stab || std::isfinite(out.stability));
}

// Broyden's rank-1 update of the tip Jacobian from `from` to `to` (a secant step:
// d(p, t) = y for dq), in the scaled norm where a translation of gamma metres
// counts as one radian, so that neither kind of joint dominates the update.
// Returns the secant mismatch |W (y - J dq)| / |W y| (W: tangent rows times gamma),
// the relative error of the old Jacobian's prediction along the step.
double ExactIK::secant_update(const Point& from, Point& to) const {
  const int n = robot_->num_tubes(), nj = robot_->num_joints();
  double dq[kMaxJoints], wdq[kMaxJoints], norm2 = 0.0;
  for (int j = 0; j < nj; ++j) {
    dq[j] = to.q[j] - from.q[j];
    const double w = j < n ? 1.0 : 1.0 / (gamma_ * gamma_);
    wdq[j] = w * dq[j];
    norm2 += dq[j] * wdq[j];
  }
  for (int k = 0; k < 6 * nj; ++k) to.jpt[k] = from.jpt[k];
  to.has_jacobian = true;
  to.exact_jacobian = false;
  if (!(norm2 > 0.0)) return 0.0;
  double mis2 = 0.0, y2 = 0.0;
  for (int k = 0; k < 6; ++k) {
    double pred = 0.0;
    for (int j = 0; j < nj; ++j) pred += from.jpt[k * nj + j] * dq[j];
    const double y = to.pt[k] - from.pt[k];
    const double r = y - pred;
    const double w = k < 3 ? 1.0 : gamma_ * gamma_;
    mis2 += w * r * r;
    y2 += w * y * y;
    const double c = r / norm2;
    for (int j = 0; j < nj; ++j) to.jpt[k * nj + j] += c * wdq[j];
  }
  return y2 > 0.0 ? std::sqrt(mis2 / y2) : 0.0;
}

// The LM core's Problem (detail/levenberg_marquardt.hpp) on the exact model: slot
// k is points_[k]; an evaluation is one exact FK solve warm from the current slot's
// twists, the Jacobian a derivative pass or a Broyden update, the rows the coupled
// limits, and a point is acceptable when it keeps the stability margin.
struct ExactIK::Problem {
  ExactIK& ik;
  Point* points[2];
  int num_joints() const { return ik.robot_->num_joints(); }
  int num_rotations() const { return ik.robot_->num_tubes(); }
  const double* lower() const { return ik.lo_; }
  const double* upper() const { return ik.hi_; }
  void add_rows(SmallQP& qp, const double* x) const {
    detail::add_coupled_rows(qp, ik.robot_->coupled_constraints(), x);
  }
  bool evaluate(const double* x, int slot, int from) {
    return ik.evaluate(x, *points[slot], points[from]->twist);
  }
  bool acceptable(int slot) const {
    return std::isnan(ik.settings_.min_stability) || points[slot]->stability >= ik.settings_.min_stability;
  }
  bool differentiate(int slot) { return ik.differentiate(*points[slot]); }
  const double* value(int slot) const { return points[slot]->pt; }
  const double* jacobian(int slot) const { return points[slot]->jpt; }
  bool has_jacobian(int slot) const { return points[slot]->has_jacobian; }
  bool exact_jacobian(int slot) const { return points[slot]->exact_jacobian; }
  double secant_update(int from, int to) { return ik.secant_update(*points[from], *points[to]); }
};

void ExactIK::run(const Vec3& pd, const Vec3& td, const double* seed, int max_evaluations,
                  IKResult& res, double start_us, bool secant) {
  const Robot& robot = *robot_;
  const int n = robot.num_tubes(), nj = robot.num_joints();
  const ExactIKSettings& s = settings_;
  double x[kMaxJoints];
  for (int j = 0; j < nj; ++j) x[j] = seed[j];
  robot.project_joints(x);  // validation guarantees a feasible set
  res.iterations = 0;
  res.evaluations = 0;
  res.status = IKStatus::kUnreachable;
  for (int j = 0; j < nj; ++j) res.q[j] = x[j];
  // The seed: the last call's final point when it is that (the loop's case: each
  // cycle starts where the last one ended; no evaluation needed), else solved warm
  // from the previous solution (in secant mode its Jacobian carried over by a
  // Broyden update when the seed is near), else (or if that fails) cold.
  bool same = have_warm_;
  for (int j = 0; j < nj && same; ++j) same = current_->q[j] == x[j];
  bool ok = same;
  bool refresh = false;  // the current point's Jacobian must be recomputed before the first step
  if (!same) {
    bool near = have_warm_ && secant && current_->has_jacobian;
    for (int j = 0; j < nj && near; ++j)
      near = std::fabs(x[j] - current_->q[j]) <= (j < n ? s.max_rotation_step : s.max_translation_step);
    if (near) *trial_ = *current_;  // keep the old point for the secant update
    ok = evaluate(x, near ? *trial_ : *current_, have_warm_ ? current_->twist : nullptr);
    ++res.evaluations;
    if (!ok && have_warm_ && res.evaluations < max_evaluations) {
      near = false;
      ok = evaluate(x, *current_, nullptr);
      ++res.evaluations;
    }
    if (ok && near) {
      refresh = secant_update(*current_, *trial_) > detail::kSecantMismatch;
      std::swap(*current_, *trial_);
    }
  }
  if (!ok) {
    have_warm_ = false;
    stability_ = std::numeric_limits<double>::quiet_NaN();
    return;  // unreachable: the exact model has no (usable) solution at the seed
  }
  have_warm_ = true;
  Problem problem{*this, {current_.get(), trial_.get()}};
  detail::LMBudget budget;
  budget.max_evaluations = max_evaluations;
  budget.max_microseconds = s.max_microseconds;
  budget.clock = clock_;
  budget.start_us = start_us;
  int cur = 0;
  detail::levenberg_marquardt(problem, s, budget, pd, td, gamma_, secant, refresh, x, res, cur);
  stability_ = problem.points[cur]->stability;
  // Leave the current point where the next call expects it.
  if (cur != 0) std::swap(*current_, *trial_);
}

const IKResult& ExactIK::solve(const Vec3& position, const Vec3& tangent, const double* seed) {
  const double start = clock_->now_us();
  Vec3 td;
  if (detail::prepare_ik_request(*robot_, position, tangent, seed, td, result_))
    run(position, td, seed, settings_.max_evaluations, result_, start, settings_.secant_updates);
  result_.microseconds = detail::elapsed_us(clock_, start);
  return result_;
}

const IKResult& ExactIK::solve_cold(const Vec3& position, const Vec3& tangent, const double* home) {
  const double start = clock_->now_us();
  const Robot& robot = *robot_;
  const int n = robot.num_tubes(), nj = robot.num_joints();
  Vec3 td;
  if (!detail::prepare_ik_request(robot, position, tangent, home, td, result_)) {
    result_.microseconds = detail::elapsed_us(clock_, start);
    return result_;
  }
  const int budget = settings_.max_evaluations;
  IKResult best;
  best.status = IKStatus::kInvalid;
  double best_stability = std::numeric_limits<double>::quiet_NaN();
  int used = 0, steps = 0, jacobians = 0;
  bool stalled = false;
  // Seeds: the home with the relative angles turned by pi (all combinations, at
  // most 8), then, while the budget lasts, pseudo-random ones (relative angles
  // anywhere, translations anywhere in their limits; a fixed sequence, so a solve
  // is repeatable), each moved rigidly toward the target first.
  const int flips = std::min(1 << (n - 1), 8);
  std::uint64_t state = 0x9E3779B97F4A7C15ull;
  auto uniform = [&state]() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0);
  };
  for (int k = 0; used < budget; ++k) {
    double seed[kMaxJoints];
    for (int j = 0; j < nj; ++j) seed[j] = home[j];
    if (k < flips) {
      for (int i = 1; i < n; ++i)
        if (k & (1 << (i - 1))) seed[i] += kPi;
    } else {
      for (int i = 1; i < n; ++i) seed[i] = home[0] + (2.0 * uniform() - 1.0) * kPi;
      for (int j = n; j < nj; ++j) {
        const double lo = std::isfinite(lo_[j]) ? lo_[j] : home[j] - 0.05;
        const double hi = std::isfinite(hi_[j]) ? hi_[j] : home[j] + 0.05;
        seed[j] = lo + (hi - lo) * uniform();
      }
    }
    robot.project_joints(seed);
    // Rigid moves toward the target: turn about z to its azimuth; move along z to
    // its height (rigid l_1 without a plate; all translations together with one,
    // then back into the limits).
    have_warm_ = false;
    if (!evaluate(seed, *current_, nullptr)) {
      ++used;
      continue;
    }
    ++used;
    const double* out = current_->pt;
    const double turn = std::atan2(position.y(), position.x()) - std::atan2(out[1], out[0]);
    if (std::isfinite(turn) && std::hypot(position.x(), position.y()) > 1e-6 &&
        std::hypot(out[0], out[1]) > 1e-6)
      for (int i = 0; i < n; ++i) seed[i] += turn;
    const double dz = position.z() - out[2];
    if (robot.base_translation() >= 0) {
      seed[n + robot.base_translation()] += dz;
    } else if (robot.front_plate()) {
      for (int j = n; j < nj; ++j) seed[j] += dz;
    }
    robot.project_joints(seed);
    have_warm_ = false;
    IKResult trial;
    run(position, td, seed, budget - used, trial, start, false);
    used += trial.evaluations;
    steps += trial.iterations;
    jacobians += trial.jacobians;
    stalled = stalled || trial.status == IKStatus::kUnreachable;
    const double score = trial.position_error + gamma_ * trial.angle_error;
    if (trial.evaluations > 0 && (best.status == IKStatus::kInvalid ||
                                  score < best.position_error + gamma_ * best.angle_error)) {
      best = trial;
      best_stability = stability_;
    }
    if (trial.status == IKStatus::kConverged) break;
    if (settings_.max_microseconds > 0 && detail::elapsed_us(clock_, start) > settings_.max_microseconds) break;
  }
  if (best.status == IKStatus::kInvalid) {  // no seed had an exact solution
    best.status = IKStatus::kUnreachable;
    for (int j = 0; j < nj; ++j) best.q[j] = home[j];
  }
  result_ = best;
  result_.evaluations = used;  // the cost of the whole search, not of the best start alone
  result_.iterations = steps;
  result_.jacobians = jacobians;
  stability_ = best_stability;
  if (result_.status != IKStatus::kConverged)
    result_.status = stalled ? IKStatus::kUnreachable : IKStatus::kBudget;
  // The warm start must belong to the returned joints: re-solve there next time.
  have_warm_ = false;
  result_.microseconds = detail::elapsed_us(clock_, start);
  return result_;
}

}  // namespace ctrkit
