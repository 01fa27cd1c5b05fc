#include "ctrkit/exact_ik.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "detail/levenberg_marquardt.hpp"

namespace ctrkit {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();
// The clearance rows aim this fraction of the activation band above the margin,
// so that a step the linearisation puts on the margin is not rejected for the
// curvature it did not see.
constexpr double kRowBuffer = 0.02;
// Moving a start clear: the clearance aimed for, above the margin, as a fraction
// of the activation band.
constexpr double kClearGoal = 0.25;
// Null-space steps: the task is held by a penalty this much stiffer than the
// step's own metric (its leak is corrected by the IK after the step).
constexpr double kTaskPenalty = 1e6;
// Seeds a cold solve inside an anatomy screens (each twice: as made and moved
// rigidly toward the target) before it tries any.
constexpr int kColdCandidates = 24;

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
  // With an anatomy: the smallest clearance found (+infinity without), its local
  // minima below the activation threshold and, once differentiated, their joint
  // gradients (kMaxClearanceMinima x nj, row-major).
  double clearance = kInf;
  ClearancePoint closest;
  int num_minima = 0;
  ClearancePoint minima[kMaxClearanceMinima];
  double cgrad[kMaxClearanceMinima * kMaxJoints] = {};
  bool has_cgrad = false;
};

struct ExactIKState::Data {
  ExactIK::Point point;
  bool have_warm = false;
  double stability = 0.0;
  IKResult result;
  ExactIK::StepAhead ahead;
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
  d.ahead = ahead_;
}

void ExactIK::restore(const ExactIKState& state) {
  const ExactIKState::Data& d = *state.data_;
  *current_ = d.point;
  have_warm_ = d.have_warm;
  stability_ = d.stability;
  result_ = d.result;
  ahead_ = d.ahead;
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
      saved_(new Point),
      clock_(&steady_ik_clock()) {
  const ExactIKSettings& s = settings_;
  if (!(s.gamma >= 0.0 && std::isfinite(s.gamma))) throw InputError("exact IK gamma must be >= 0");
  if (!(s.position_tolerance > 0.0) || !(s.angle_tolerance > 0.0))
    throw InputError("exact IK tolerances must be > 0");
  if (s.max_evaluations < 1 || s.max_evaluations > 100000)
    throw InputError("exact IK max_evaluations must be in [1, 100000]");
  if (!(s.max_microseconds >= 0.0)) throw InputError("exact IK max_microseconds must be >= 0");
  if (!(s.initial_damping > 0.0 && s.initial_damping < 1e6))
    throw InputError("exact IK initial_damping must be in (0, 1e6)");
  if (!(s.max_rotation_step > 0.0 && s.max_translation_step > 0.0))
    throw InputError("exact IK step limits must be > 0");
  if (robot.num_joints() > kMaxJoints) throw InputError("too many joints for the exact IK");
  if (!(s.clearance >= 0.0 && s.clearance <= 0.05))
    throw InputError("exact IK clearance must be in [0, 0.05] m");
  if (!(s.clearance_activation > 0.0 && s.clearance_activation <= 0.05))
    throw InputError("exact IK clearance_activation must be in (0, 0.05] m");
  const NullSpaceSettings& ns = s.null_space;
  if (ns.max_steps < 0 || ns.max_steps > 10000 || ns.max_evaluations < 0 || ns.max_evaluations > 1000000)
    throw InputError("exact IK null_space: max_steps must be in [0, 10000], max_evaluations in [0, 1e6]");
  if (!(ns.clearance_weight >= 0.0 && ns.stability_weight >= 0.0 && ns.limits_weight >= 0.0) ||
      !std::isfinite(ns.clearance_weight + ns.stability_weight + ns.limits_weight))
    throw InputError("exact IK null_space weights must be finite and >= 0");
  if (!(ns.comfort_clearance > 0.0 && ns.comfort_clearance <= s.clearance_activation))
    throw InputError("exact IK null_space comfort_clearance must be in (0, clearance_activation]");
  if (!(ns.comfort_stability > 0.0 && std::isfinite(ns.comfort_stability)))
    throw InputError("exact IK null_space comfort_stability must be > 0");
  last_clearance_.clearance = run_clearance_.clearance = kInf;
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

void ExactIK::set_clearance(double clearance) {
  if (!(clearance >= 0.0 && clearance <= 0.05))
    throw std::invalid_argument("exact IK clearance must be in [0, 0.05] m");
  settings_.clearance = clearance;
}

void ExactIK::set_anatomy(std::shared_ptr<const Anatomy> anatomy, const ClearanceSettings& clearance) {
  if (anatomy == nullptr) {
    clearance_.reset();
  } else {
    clearance_ = std::make_unique<BackboneClearance>(*robot_, std::move(anatomy), clearance);
  }
  have_warm_ = false;  // the current point's clearance belongs to the old anatomy
  last_clearance_ = ClearancePoint();
  last_clearance_.clearance = kInf;
}

bool ExactIK::warm_start(const double* q, const double* twist) {
  double x[kMaxJoints];
  for (int j = 0; j < robot_->num_joints(); ++j) x[j] = q[j];
  robot_->project_joints(x);
  have_warm_ = twist != nullptr && evaluate(x, *current_, twist);
  ahead_ = StepAhead();  // a new start: nothing to continue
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
  out.has_cgrad = false;
  out.num_minima = 0;
  if (clearance_ != nullptr) {
    const ClearanceResult& c = clearance_->evaluate(fk, q, settings_.clearance + settings_.clearance_activation);
    if (!c.valid) return false;
    out.clearance = c.closest.clearance;
    out.closest = c.closest;
    out.num_minima = c.num_minima;
    for (int k = 0; k < c.num_minima; ++k) out.minima[k] = c.minima[k];
  } else {
    out.clearance = kInf;
    out.closest = ClearancePoint();
    out.closest.clearance = kInf;
  }
  return true;
}

bool ExactIK::differentiate(Point& out) {
  const int nj = robot_->num_joints();
  fk_.adopt_unloaded(out.q, out.psi, out.tip_bishop, out.tip);
  const bool stab = !std::isnan(settings_.min_stability);
  if (clearance_ != nullptr && out.num_minima > 0) {
    // One pass: the tip's Jacobian and the backbone's at the clearance minima.
    clearance_->gradients_of(fk_, out.minima, out.num_minima, out.cgrad, &out.d);
    bool ok = true;
    for (int k = 0; k < out.num_minima * nj; ++k) ok = ok && std::isfinite(out.cgrad[k]);
    out.has_cgrad = ok;
    if (!ok) return false;
  } else {
    fk_.derivatives(kJointJacobian, out.d);
    out.has_cgrad = true;
  }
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
    const Robot& r = *ik.robot_;
    detail::add_coupled_rows(qp, r.coupled_constraints(), x);
    if (ik.clearance_ == nullptr) return;
    // The clearance rows of the point the step starts from (the slot at x).
    const int nj = r.num_joints();
    const Point* at = points[0];
    for (int j = 0; j < nj; ++j)
      if (points[0]->q[j] != x[j]) at = points[1];
    ik.add_clearance_rows(qp, *at, kMaxQPRows - qp.m);
  }
  bool evaluate(const double* x, int slot, int from) {
    return ik.evaluate(x, *points[slot], points[from]->twist);
  }
  bool acceptable(int slot) const {
    const Point& p = *points[slot];
    if (!std::isnan(ik.settings_.min_stability) && !(p.stability >= ik.settings_.min_stability)) return false;
    // Clear of the anatomy, or (from a start below the margin) clearer than before.
    return p.clearance >= ik.settings_.clearance || p.clearance > points[1 - slot]->clearance;
  }
  bool differentiate(int slot) { return ik.differentiate(*points[slot]); }
  const double* value(int slot) const { return points[slot]->pt; }
  const double* jacobian(int slot) const { return points[slot]->jpt; }
  // A point with clearance minima needs their gradients too: a Broyden update
  // of the tip Jacobian does not give them, so such a point is differentiated.
  bool has_jacobian(int slot) const {
    return points[slot]->has_jacobian && (points[slot]->num_minima == 0 || points[slot]->has_cgrad);
  }
  bool exact_jacobian(int slot) const { return points[slot]->exact_jacobian; }
  double secant_update(int from, int to) { return ik.secant_update(*points[from], *points[to]); }
};

void ExactIK::add_clearance_rows(SmallQP& qp, const Point& pt, int room) const {
  const int nj = robot_->num_joints(), n = robot_->num_tubes();
  const double goal = settings_.clearance + kRowBuffer * settings_.clearance_activation;
  for (int k = 0; k < pt.num_minima && k < room; ++k) {
    const double* g = pt.cgrad + k * nj;
    // c_k + g_k . dq >= goal, asking at most half of what the trust region allows
    // (a start below the margin climbs over several steps, the QP stays feasible).
    double reach = 0.0;
    for (int j = 0; j < nj; ++j)
      reach += std::fabs(g[j]) * (j < n ? settings_.max_rotation_step : settings_.max_translation_step);
    qp.add_row(g, std::min(goal - pt.minima[k].clearance, 0.5 * reach));
  }
}

bool ExactIK::move_clear(double* x, int max_evaluations, IKResult& res, double start_us) {
  const Robot& robot = *robot_;
  const int n = robot.num_tubes(), nj = robot.num_joints();
  const double margin = settings_.clearance, goal = margin + kClearGoal * settings_.clearance_activation;
  // The step: (nearly) the smallest (rad, and m scaled by gamma as the secant metric
  // does) that lifts the minima to the goal, within the limits and a trust region
  // that halves when a step does not raise the clearance.
  JointMatrix metric = JointMatrix::Zero(nj, nj);
  for (int j = 0; j < nj; ++j) metric(j, j) = j < n ? 1.0 : 1.0 / (gamma_ * gamma_);
  double scale = 1.0;
  SmallQP qp;
  while (current_->clearance < goal) {
    if (res.evaluations + 2 > max_evaluations ||
        (settings_.max_microseconds > 0.0 && detail::elapsed_us(clock_, start_us) > settings_.max_microseconds))
      break;
    if (!current_->has_cgrad || !current_->exact_jacobian) {
      ++res.evaluations;
      ++res.jacobians;
      if (!differentiate(*current_)) break;
    }
    // The minima below the goal as least squares on their linearised deficits (a
    // compromise where they conflict: always solvable), those above it as rows
    // (they may approach the goal, not cross it).
    qp.reset(nj);
    for (int j = 0; j < nj; ++j) {
      const double cap = scale * (j < n ? settings_.max_rotation_step : settings_.max_translation_step);
      qp.add_bound(j, std::max(lo_[j] - x[j], -cap), +1);
      qp.add_bound(j, std::min(hi_[j] - x[j], cap), -1);
    }
    detail::add_coupled_rows(qp, robot.coupled_constraints(), x);
    JointMatrix H = metric;
    double lin[kMaxJoints] = {};
    double g2 = 0.0;
    for (int k = 0; k < current_->num_minima; ++k)
      for (int j = 0; j < nj; ++j) g2 += current_->cgrad[k * nj + j] * current_->cgrad[k * nj + j] / metric(j, j);
    const double mu = 1e4 / std::max(g2, 1e-300);
    for (int k = 0; k < current_->num_minima; ++k) {
      const double* g = current_->cgrad + k * nj;
      const double deficit = goal - current_->minima[k].clearance;
      if (deficit > 0.0) {
        for (int i = 0; i < nj; ++i) {
          lin[i] -= mu * deficit * g[i];
          for (int j = 0; j < nj; ++j) H(i, j) += mu * g[i] * g[j];
        }
      } else if (qp.m < kMaxQPRows) {
        qp.add_row(g, deficit);
      }
    }
    bool improved = false;
    double xn[kMaxJoints];
    if (qp.solve(H, lin) == QPStatus::kSolved) {
      for (int j = 0; j < nj; ++j) xn[j] = std::min(std::max(x[j] + qp.x[j], lo_[j]), hi_[j]);
      ++res.evaluations;
      improved = evaluate(xn, *trial_, current_->twist) && trial_->clearance > current_->clearance &&
                 (std::isnan(settings_.min_stability) || trial_->stability >= settings_.min_stability);
    }
    if (improved) {
      std::swap(current_, trial_);
      for (int j = 0; j < nj; ++j) x[j] = xn[j];
      scale = std::min(1.0, 2.0 * scale);
    } else {
      scale *= 0.5;
      if (scale < 1e-3) break;
    }
  }
  for (int j = 0; j < nj; ++j) res.q[j] = x[j];
  return current_->clearance >= margin;
}

double ExactIK::objective(const Point& pt, double* terms) const {
  const NullSpaceSettings& ns = settings_.null_space;
  const int nj = robot_->num_joints();
  double tc = 0.0, ts = 0.0, tl = 0.0;
  if (clearance_ != nullptr)
    for (int k = 0; k < pt.num_minima; ++k) {
      const double u = std::max(0.0, 1.0 - (pt.minima[k].clearance - settings_.clearance) / ns.comfort_clearance);
      tc += 0.5 * u * u;
    }
  if (std::isfinite(pt.stability)) {
    const double v = std::max(0.0, 1.0 - pt.stability / ns.comfort_stability);
    ts = 0.5 * v * v;
  }
  for (int j = 0; j < nj; ++j)
    if (std::isfinite(lo_[j]) && std::isfinite(hi_[j]) && hi_[j] > lo_[j]) {
      const double z = (pt.q[j] - 0.5 * (lo_[j] + hi_[j])) / (0.5 * (hi_[j] - lo_[j]));
      tl += 0.5 * z * z;
    }
  terms[0] = tc;
  terms[1] = ts;
  terms[2] = tl;
  return ns.clearance_weight * tc + ns.stability_weight * ts + ns.limits_weight * tl;
}

// The gradients of the three terms (unweighted; kMaxJoints apart in `grads`).
bool ExactIK::objective_gradient(Point& pt, double* grads, int& evaluations) {
  const NullSpaceSettings& ns = settings_.null_space;
  const int n = robot_->num_tubes(), nj = robot_->num_joints();
  if (!pt.exact_jacobian || (pt.num_minima > 0 && !pt.has_cgrad)) {
    ++evaluations;
    if (!differentiate(pt)) return false;
  }
  double* gc = grads;
  double* gs = grads + kMaxJoints;
  double* gl = grads + 2 * kMaxJoints;
  for (int j = 0; j < nj; ++j) {
    gc[j] = gs[j] = gl[j] = 0.0;
    if (std::isfinite(lo_[j]) && std::isfinite(hi_[j]) && hi_[j] > lo_[j]) {
      const double half = 0.5 * (hi_[j] - lo_[j]);
      gl[j] = (pt.q[j] - 0.5 * (lo_[j] + hi_[j])) / (half * half);
    }
  }
  if (clearance_ != nullptr)
    for (int k = 0; k < pt.num_minima; ++k) {
      const double u = std::max(0.0, 1.0 - (pt.minima[k].clearance - settings_.clearance) / ns.comfort_clearance);
      for (int j = 0; j < nj; ++j) gc[j] -= u / ns.comfort_clearance * pt.cgrad[k * nj + j];
    }
  const double v = std::isfinite(pt.stability) ? std::max(0.0, 1.0 - pt.stability / ns.comfort_stability) : 0.0;
  if (ns.stability_weight > 0.0 && v > 0.0) {
    // The stability measure has no analytic derivative here: forward differences
    // on the point's branch, one FK solve a joint.
    double q[kMaxJoints];
    for (int j = 0; j < nj; ++j) q[j] = pt.q[j];
    for (int j = 0; j < nj; ++j) {
      double h = j < n ? 1e-4 : 1e-5;
      if (q[j] + h > hi_[j]) h = -h;
      q[j] += h;
      const FKResult& r = tracking_.solve(q, pt.twist);
      ++evaluations;
      q[j] = pt.q[j];
      if (!r.converged || !std::isfinite(r.stability)) continue;
      gs[j] = -v / ns.comfort_stability * (stability_of(r) - pt.stability) / h;
    }
  }
  return true;
}

void ExactIK::null_space(const Vec3& pd, const Vec3& td, double* x, IKResult& res, double start_us) {
  null_report_ = NullSpaceReport();
  const NullSpaceSettings& ns = settings_.null_space;
  const Robot& robot = *robot_;
  const int n = robot.num_tubes(), nj = robot.num_joints();
  if (ns.max_steps <= 0 || nj <= task_dimension() || res.status != IKStatus::kConverged) return;
  LMSettings lm = settings_;
  if (position_only_) lm.angle_tolerance = kInf;
  const double gamma = task_gamma();
  double terms[3];
  double h = objective(*current_, terms);
  null_report_.objective_before = null_report_.objective_after = h;
  null_report_.clearance_term_before = null_report_.clearance_term_after = terms[0];
  null_report_.stability_term_before = null_report_.stability_term_after = terms[1];
  null_report_.limits_term_before = null_report_.limits_term_after = terms[2];
  JointMatrix metric = JointMatrix::Zero(nj, nj);
  double trace_w = 0.0;
  for (int j = 0; j < nj; ++j) {
    metric(j, j) = j < n ? 1.0 : 1.0 / (gamma_ * gamma_);
    trace_w += metric(j, j);
  }
  int evals = 0;
  // The step's size in the metric W (rad; m over gamma), set through the metric's
  // weight rho = |grad|_W^-1 / radius: doubled after a kept step, quartered after
  // a refused one (a trust region that does not depend on the weights' scale).
  double radius = 0.1;
  double saved_x[kMaxJoints];
  SmallQP qp;
  while (null_report_.steps < ns.max_steps && evals < ns.max_evaluations) {
    if (settings_.max_microseconds > 0.0 && detail::elapsed_us(clock_, start_us) > settings_.max_microseconds) break;
    double grads[3 * kMaxJoints], grad[kMaxJoints];
    if (!objective_gradient(*current_, grads, evals)) break;
    const double weight[3] = {ns.clearance_weight, ns.stability_weight, ns.limits_weight};
    for (int j = 0; j < nj; ++j)
      grad[j] = weight[0] * grads[j] + weight[1] * grads[kMaxJoints + j] + weight[2] * grads[2 * kMaxJoints + j];
    double jr[6 * kMaxJoints];
    detail::task_jacobian(current_->pt, current_->jpt, nj, td, gamma, jr);
    // min  (kappa / 2) |J dq|^2 + (rho / 2) dq^T W dq + grad . dq: the task held by
    // a stiff penalty, the step in its null space descending h (the task's residual,
    // within its tolerance, is left to the IK after the step: with the penalty's
    // stiffness it would outweigh h).
    JointMatrix jtj(nj, nj);
    double trace_j = 0.0;
    for (int i = 0; i < nj; ++i)
      for (int j = 0; j <= i; ++j) {
        double v = 0.0;
        for (int k = 0; k < 6; ++k) v += jr[k * nj + i] * jr[k * nj + j];
        jtj(i, j) = jtj(j, i) = v;
        if (i == j) trace_j += v;
      }
    // H and the QP scale together with rho, so an unconstrained step is proportional
    // to 1 / rho: solved once at a reference rho, then at the rho that makes it
    // `radius` long in W (the null space may hold only a small share of the gradient).
    auto solve_step = [&](double rho) {
      const double kappa = kTaskPenalty * rho * trace_w / std::max(trace_j, 1e-300);
      const JointMatrix H = kappa * jtj + rho * metric;
      qp.reset(nj);
      for (int j = 0; j < nj; ++j) {
        const double cap = j < n ? settings_.max_rotation_step : settings_.max_translation_step;
        qp.add_bound(j, std::max(lo_[j] - x[j], -cap), +1);
        qp.add_bound(j, std::min(hi_[j] - x[j], cap), -1);
      }
      detail::add_coupled_rows(qp, robot.coupled_constraints(), x);
      if (clearance_ != nullptr) add_clearance_rows(qp, *current_, kMaxQPRows - qp.m);
      return qp.solve(H, grad) == QPStatus::kSolved;
    };
    auto w_norm = [&]() {
      double v = 0.0;
      for (int j = 0; j < nj; ++j) v += metric(j, j) * qp.x[j] * qp.x[j];
      return std::sqrt(v);
    };
    double gnorm2 = 0.0;
    for (int j = 0; j < nj; ++j) gnorm2 += grad[j] * grad[j] / metric(j, j);
    if (!(gnorm2 > 0.0)) break;  // every goal met
    double rho = std::sqrt(gnorm2);
    bool solved = solve_step(rho);
    if (solved) {
      const double len = w_norm();
      if (!(len > 0.0)) break;  // no feasible direction lowers h
      rho *= len / radius;
      solved = solve_step(rho);
    }
    if (!solved) {
      radius *= 0.25;
      if (radius < 1e-7) break;
      continue;
    }
    // The model's decrease of h along the step (the penalty's share excluded).
    double dec = 0.0;
    for (int j = 0; j < nj; ++j) {
      dec -= grad[j] * qp.x[j];
      for (int i = 0; i < nj; ++i) dec -= 0.5 * rho * metric(i, j) * qp.x[i] * qp.x[j];
    }
    if (!(dec > 1e-9 * std::max(h, 1e-12))) break;  // nothing left to gain in the null space
    *saved_ = *current_;
    for (int j = 0; j < nj; ++j) saved_x[j] = x[j];
    double xn[kMaxJoints];
    for (int j = 0; j < nj; ++j) xn[j] = std::min(std::max(x[j] + qp.x[j], lo_[j]), hi_[j]);
    bool kept = false;
    IKResult back;
    ++evals;
    if (evaluate(xn, *trial_, current_->twist) &&
        (std::isnan(settings_.min_stability) || trial_->stability >= settings_.min_stability) &&
        (clearance_ == nullptr || trial_->clearance >= settings_.clearance)) {
      std::swap(*current_, *trial_);
      for (int j = 0; j < nj; ++j) x[j] = xn[j];
      // The task back to its tolerance from there.
      Problem problem{*this, {current_.get(), trial_.get()}};
      detail::LMBudget budget;
      budget.max_evaluations = std::min(40, ns.max_evaluations - evals);
      budget.max_microseconds = settings_.max_microseconds;
      budget.clock = clock_;
      budget.start_us = start_us;
      int cur = 0;
      if (budget.max_evaluations > 0) {
        detail::levenberg_marquardt(problem, lm, budget, pd, td, gamma, false, false, x, back, cur);
        if (cur != 0) std::swap(*current_, *trial_);
        evals += back.evaluations;
        double nt[3];
        const double hn = objective(*current_, nt);
        kept = back.status == IKStatus::kConverged && hn < h - 1e-9 * std::max(h, 1e-12);
        if (kept) {
          h = hn;
          for (int t = 0; t < 3; ++t) terms[t] = nt[t];
          null_report_.objective_after = h;
          null_report_.clearance_term_after = terms[0];
          null_report_.stability_term_after = terms[1];
          null_report_.limits_term_after = terms[2];
        }
      }
    }
    if (kept) {
      ++null_report_.steps;
      radius = std::min(2.0 * radius, 1.0);
      for (int j = 0; j < nj; ++j) res.q[j] = x[j];
      res.position = back.position;
      res.tangent = back.tangent;
      res.position_error = back.position_error;
      res.angle_error = back.angle_error;
      res.iterations += back.iterations;
      res.jacobians += back.jacobians;
    } else {
      *current_ = *saved_;
      for (int j = 0; j < nj; ++j) x[j] = saved_x[j];
      radius *= 0.25;
      if (radius < 1e-7) break;
    }
  }
  null_report_.evaluations = evals;
  res.evaluations += evals;
  stability_ = current_->stability;
}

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
    run_clearance_ = ClearancePoint();
    run_clearance_.clearance = std::numeric_limits<double>::quiet_NaN();
    return;  // unreachable: the exact model has no (usable) solution at the seed
  }
  have_warm_ = true;
  if (clearance_ != nullptr && current_->clearance < s.clearance && !move_clear(x, max_evaluations, res, start_us)) {
    // No clear start: the task is not attempted through the wall.
    const double* pt = current_->pt;
    res.status = IKStatus::kUnreachable;
    res.position = Vec3(pt[0], pt[1], pt[2]);
    res.tangent = Vec3(pt[3], pt[4], pt[5]);
    detail::TaskError e;
    detail::task_error(pt, pd, td, task_gamma(), e);
    res.position_error = e.position_error;
    res.angle_error = e.angle_error;
    stability_ = current_->stability;
    run_clearance_ = current_->closest;
    return;
  }
  LMSettings lm = s;
  if (position_only_) lm.angle_tolerance = kInf;
  Problem problem{*this, {current_.get(), trial_.get()}};
  detail::LMBudget budget;
  budget.max_evaluations = max_evaluations;
  budget.max_microseconds = s.max_microseconds;
  budget.clock = clock_;
  budget.start_us = start_us;
  int cur = 0;
  detail::levenberg_marquardt(problem, lm, budget, pd, td, task_gamma(), secant, refresh, x, res, cur);
  stability_ = problem.points[cur]->stability;
  // Leave the current point where the next call expects it.
  if (cur != 0) std::swap(*current_, *trial_);
  run_clearance_ = current_->closest;
}

bool ExactIK::step_ahead(const double* seed, double* ahead) const {
  const int nj = robot_->num_joints();
  const StepAhead& a = ahead_;
  if (!settings_.step_ahead || !a.ahead_ok || !have_warm_ || nj > task_dimension()) return false;
  for (int j = 0; j < nj; ++j)
    if (seed[j] != a.answer[j] || current_->q[j] != a.answer[j]) return false;  // not a continuation
  for (int j = 0; j < nj; ++j) ahead[j] = 2.0 * a.answer[j] - a.before[j];
  double projected[kMaxJoints];
  std::copy(ahead, ahead + nj, projected);
  robot_->project_joints(projected);
  for (int j = 0; j < nj; ++j)
    if (projected[j] != ahead[j]) return false;  // the step ahead leaves the limits: from the answer
  return true;
}

const IKResult& ExactIK::solve(const Vec3& position, const Vec3& tangent, const double* seed) {
  const double start = clock_->now_us();
  Vec3 td;
  null_report_ = NullSpaceReport();
  if (detail::prepare_ik_request(*robot_, position, tangent, seed, td, result_)) {
    double ahead[kMaxJoints];
    run(position, td, step_ahead(seed, ahead) ? ahead : seed, settings_.max_evaluations, result_, start,
        settings_.secant_updates);
    if (have_warm_) {
      null_space(position, td, result_.q, result_, start);
      run_clearance_ = current_->closest;
    }
  }
  const int nj = robot_->num_joints();
  const bool converged = result_.status == IKStatus::kConverged;
  StepAhead& a = ahead_;
  a.ahead_ok = converged && a.answer_ok;
  if (a.ahead_ok) std::copy(a.answer, a.answer + nj, a.before);
  if (converged) std::copy(result_.q, result_.q + nj, a.answer);
  a.answer_ok = converged;
  last_clearance_ = run_clearance_;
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
  null_report_ = NullSpaceReport();
  ahead_ = StepAhead();  // a new start: nothing to continue
  const int budget = settings_.max_evaluations;
  IKResult best;
  best.status = IKStatus::kInvalid;
  double best_stability = std::numeric_limits<double>::quiet_NaN();
  // With an anatomy, a clear answer ranks before any that is not, and among those
  // the clearer first (the closest approach of a scene the IK cannot do clear).
  ClearancePoint best_clearance;
  best_clearance.clearance = std::numeric_limits<double>::quiet_NaN();
  auto clear_of = [&](const IKResult& r, const ClearancePoint& c) {
    return clearance_ == nullptr || (r.evaluations > 0 && c.clearance >= settings_.clearance);
  };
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
  auto make_seed = [&](int k, double* seed) {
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
  };
  // Rigid moves toward the target from the tip `out` of `seed`: turn about z to its
  // azimuth; move along z to its height (rigid l_1 without a plate; all
  // translations together with one, then back into the limits).
  auto rigid_move = [&](double* seed, const double* out) {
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
  };
  // One start: the IK from `seed`, the best answer so far kept. True when it converged.
  auto attempt = [&](const double* seed) {
    have_warm_ = false;
    IKResult trial;
    run(position, td, seed, budget - used, trial, start, false);
    used += trial.evaluations;
    steps += trial.iterations;
    jacobians += trial.jacobians;
    stalled = stalled || trial.status == IKStatus::kUnreachable;
    const double gamma = task_gamma();
    const double score = trial.position_error + gamma * trial.angle_error;
    const bool clear = clear_of(trial, run_clearance_), best_clear = clear_of(best, best_clearance);
    bool better = best.status == IKStatus::kInvalid;
    if (!better && clear != best_clear)
      better = clear;
    else if (!better && clear)
      better = score < best.position_error + gamma * best.angle_error;
    else if (!better)
      better = run_clearance_.clearance > best_clearance.clearance;
    if (trial.evaluations > 0 && better) {
      best = trial;
      best_stability = stability_;
      best_clearance = run_clearance_;
    }
    if (trial.status != IKStatus::kConverged) return false;
    // The search's answer is the current point: its null space next.
    null_space(position, td, best.q, best, start);
    used += null_report_.evaluations;
    best.evaluations -= null_report_.evaluations;  // counted once, in `used`
    best_stability = stability_;
    best_clearance = current_->closest;
    return true;
  };
  auto time_spent = [&]() {
    return settings_.max_microseconds > 0 && detail::elapsed_us(clock_, start) > settings_.max_microseconds;
  };
  if (clearance_ == nullptr) {
    for (int k = 0; used < budget; ++k) {
      double seed[kMaxJoints];
      make_seed(k, seed);
      have_warm_ = false;
      ++used;
      if (!evaluate(seed, *current_, nullptr)) continue;
      rigid_move(seed, current_->pt);
      if (attempt(seed) || time_spent()) break;
    }
  } else {
    // Inside an anatomy most seeds are through a wall, and moving a backbone clear
    // from deep in it may not succeed: the seeds (each as made and moved rigidly)
    // are evaluated first, then tried clear ones first, nearest the target first,
    // then the others, clearest first.
    struct Candidate {
      double q[kMaxJoints];
      double clearance, score;
    };
    Candidate cand[2 * kColdCandidates];
    int count = 0;
    const int screen = std::min(2 * kColdCandidates, budget / 3);
    for (int k = 0; k < kColdCandidates && used + 2 <= screen; ++k) {
      double seed[kMaxJoints];
      make_seed(k, seed);
      for (int variant = 0; variant < 2; ++variant) {
        have_warm_ = false;
        ++used;
        if (!evaluate(seed, *current_, nullptr)) break;
        Candidate& c = cand[count++];
        for (int j = 0; j < nj; ++j) c.q[j] = seed[j];
        detail::TaskError e;
        detail::task_error(current_->pt, position, td, task_gamma(), e);
        c.clearance = current_->clearance;
        c.score = e.position_error + task_gamma() * e.angle_error;
        if (variant == 0) rigid_move(seed, current_->pt);
      }
    }
    const double margin = settings_.clearance;
    std::sort(cand, cand + count, [margin](const Candidate& a, const Candidate& b) {
      const bool ca = a.clearance >= margin, cb = b.clearance >= margin;
      if (ca != cb) return ca;
      return ca ? a.score < b.score : a.clearance > b.clearance;
    });
    for (int k = 0; k < count && used < budget; ++k)
      if (attempt(cand[k].q) || time_spent()) break;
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
  last_clearance_ = best_clearance;
  if (result_.status != IKStatus::kConverged)
    result_.status = stalled ? IKStatus::kUnreachable : IKStatus::kBudget;
  // The warm start must belong to the returned joints: re-solve there next time.
  have_warm_ = false;
  result_.microseconds = detail::elapsed_us(clock_, start);
  return result_;
}

}  // namespace ctrkit
