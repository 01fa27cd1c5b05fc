// Inverse kinematics on the exact model (issue 12 item 3): no fitted model.
//
// Damped Newton / Levenberg-Marquardt in the joints on the error of paper eq.
// 9-10 (position, and the tangent error scaled by gamma), exactly as the IK on
// the real-time model (inverse_kinematics.hpp), but every evaluation is the exact
// forward kinematics (the boundary-value problem, warm-started Newton shooting,
// ForwardKinematics) and the Jacobian of an accepted point is the exact
// derivative of it: the variational equations of the tip initial-value pass and
// the implicit-function theorem through the converged shooting
// (LoadedForwardKinematics::derivatives at zero load, on the adopted unloaded
// solution), not finite differences.
//
// Constraints: every iterate satisfies the joint limits and the robot's coupled
// limits (carriage spacing, distal extension). The step is the minimiser of the
// damped quadratic model subject to those limits and to the per-iteration trust
// region, a small QP (small_qp.hpp, Goldfarb-Idnani), so the solver slides along
// an active limit instead of stopping at it.
//
// Stability: with `min_stability` set, a trial point whose stability measure
// (FKResult::stability, docs/stability.md: min over s of det X(s), > 0 stable,
// computed by every FK solve) is below it is rejected like a step that raises the
// error, so no accepted iterate (hence no commanded configuration) lies below the
// margin. A different measure plugs in at ExactIK::stability_of (one place).
//
// Anatomy (set_anatomy, docs/clearance.md): every accepted iterate keeps the
// backbone's clearance from the anatomy at or above `clearance` (a trial below it
// is rejected like one below the stability margin), and the clearance's local
// minima near the margin enter the step's QP as rows, as the coupled limits do:
// c_k + g_k . dq >= clearance, with g_k the minimum's joint gradient from the
// derivative pass. A start below the margin is first moved clear (the smallest
// joint step that raises the minima above it, repeated).
//
// Redundancy (NullSpaceSettings): once the task is reached, a robot with more
// joints than the task has dimensions (5 for a position and tangent, 3 for a
// position alone: set_position_only) moves in the task's null space to lower a
// secondary objective: clearance first, then the stability measure, then the
// distance from the joint limits (weights in NullSpaceSettings).
//
// Budget: counted in FK evaluations (each trial point is one exact FK solve plus
// its derivative pass), not in outer iterations, and optionally in wall-clock
// microseconds. solve() allocates nothing.
#pragma once

#include <limits>
#include <memory>

#include "ctrkit/clearance.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/inverse_kinematics.hpp"
#include "ctrkit/loaded_kinematics.hpp"

namespace ctrkit {

/// Secondary goals of a redundant robot, served in the task's null space once the
/// task is reached (docs/clearance.md, "Redundancy"). The objective, lowered step
/// by step with the task kept, is
///
///   h(q) = w_c sum_k u_k^2 / 2 + w_s v^2 / 2 + w_l sum_j ((q_j - mid_j) / half_j)^2 / 2
///
/// u_k = max(0, 1 - (c_k - clearance) / comfort_clearance) over the clearance's
/// local minima c_k (1 at the margin, 0 from comfort_clearance above it);
/// v = max(0, 1 - stability / comfort_stability); the last sum over the joints
/// with finite limits (mid-range and half-range). Each term is 0 where it does
/// not matter and of order 1 where it does, so the weights state the priority.
struct NullSpaceSettings {
  /// Null-space steps (each: a step that lowers h with the task held to first
  /// order, then the task restored by the IK); 0: none.
  int max_steps = 0;
  /// Evaluations all the steps may spend together.
  int max_evaluations = 400;
  double clearance_weight = 1.0;
  /// m above the scene's clearance: no preference beyond it (at most the IK's
  /// clearance_activation: only minima below that are known).
  double comfort_clearance = 2e-3;
  double stability_weight = 1e-2;
  /// The stability measure above which there is no preference (0.5: the margin
  /// the fitted model's domain is snap-free by).
  double comfort_stability = 0.5;
  double limits_weight = 1e-4;
};

/// What the null-space steps of the last solve did.
struct NullSpaceReport {
  int steps = 0;        ///< accepted steps
  int evaluations = 0;  ///< spent on them (included in IKResult::evaluations)
  /// h and its three terms (before the weights) before the first step and after the last.
  double objective_before = 0.0, objective_after = 0.0;
  double clearance_term_before = 0.0, clearance_term_after = 0.0;
  double stability_term_before = 0.0, stability_term_after = 0.0;
  double limits_term_before = 0.0, limits_term_after = 0.0;
};

/// The exact IK's settings: LMSettings (gamma, tolerances, damping, trust
/// region, time budget; here with tolerances 1e-7 m and 1e-7 rad) and its
/// budget in evaluations.
struct ExactIKSettings : LMSettings {
  ExactIKSettings() {
    position_tolerance = 1e-7;
    angle_tolerance = 1e-7;
  }
  /// Evaluations per call: an exact FK solve (a trial point), or an analytic
  /// Jacobian pass; the budget is checked before each.
  int max_evaluations = 60;
  /// Warm solves (solve(), the loop's): after the first step, update the tip
  /// Jacobian by Broyden's rank-1 secant formula from the FK evaluations instead of
  /// a derivative pass at every accepted point; the analytic Jacobian is recomputed
  /// only when the updated one mispredicts a step (relative secant mismatch above
  /// 0.1), a step it proposes fails, or progress stalls. Cold solves always use the
  /// analytic Jacobian. false: analytic at every accepted point.
  bool secant_updates = true;
  /// Warm solves (solve()) that continue from the last answer (the seed is it) after
  /// two converged calls start one step ahead, at 2 q_last - q_before, on a robot
  /// with no more joints than the task has dimensions (5, or 3 for position alone)
  /// and when that point is inside the limits. At a singular point of the task two
  /// solution branches meet; seeded from the answer alone the IK may leave on the
  /// other one (and later stop at a joint limit the target's own branch never
  /// reaches), seeded ahead it continues along the branch it came on. Redundant
  /// robots are not extrapolated: that would carry the drift of their free joints
  /// into the limits. The loop's IK (ExactCycleIK::loop_settings) turns it on.
  bool step_ahead = false;
  /// Reject iterates whose stability measure is below this (NaN: no check).
  double min_stability = std::numeric_limits<double>::quiet_NaN();
  /// The exact model's integration settings and the shooting tolerance.
  LoadedFKSettings fk;
  /// With an anatomy (ExactIK::set_anatomy): the clearance every accepted iterate
  /// keeps, m (the scene's `clearance`).
  double clearance = 0.0;
  /// Minima of the clearance below clearance + clearance_activation (m) become
  /// rows of the step.
  double clearance_activation = 2e-3;
  NullSpaceSettings null_space;
};

class ExactIK;
struct SmallQP;

/// What a warm ExactIK::solve continues from (the current point with its exact
/// solution and Jacobian, the last result): ExactIK::save / restore, so
/// that a planner can try a move from the state the loop's IK will have and go
/// back (bead_task.py). Copyable.
class ExactIKState {
 public:
  ExactIKState();
  ~ExactIKState();
  ExactIKState(const ExactIKState& other);
  ExactIKState& operator=(const ExactIKState& other);

 private:
  friend class ExactIK;
  struct Data;
  std::unique_ptr<Data> data_;
};

/// Warm-started exact-model IK; reuse one object for a sequence of targets.
class ExactIK {
 public:
  explicit ExactIK(const Robot& robot, ExactIKSettings settings = {});
  ~ExactIK();
  ExactIK(const ExactIK&) = delete;
  ExactIK& operator=(const ExactIK&) = delete;

  const Robot& robot() const { return *robot_; }
  const ExactIKSettings& settings() const { return settings_; }
  double gamma() const { return gamma_; }
  /// Changes the evaluation and time budgets of later calls (the loop's per-cycle budget).
  void set_budget(int max_evaluations, double max_microseconds);
  /// The clock of the time budget (nullptr: steady_ik_clock()); must outlive this.
  void set_clock(IKClock* clock) { clock_ = clock != nullptr ? clock : &steady_ik_clock(); }

  /// From `seed` (num_joints values, e.g. the previous cycle's solution; moved
  /// into the limits first if outside). Rotations are not wrapped: the branch of
  /// the seed is kept.
  const IKResult& solve(const Vec3& position, const Vec3& tangent, const double* seed);
  /// Without a previous solution: from `home` turned rigidly toward the target's
  /// azimuth and moved along z to its height (l_1, or all translations with a
  /// plate), then the same from the home with the relative angles turned by pi,
  /// then from a fixed pseudo-random sequence of seeds, until one converges or the
  /// evaluation budget is spent.
  const IKResult& solve_cold(const Vec3& position, const Vec3& tangent, const double* home);
  /// Makes joints q the current point, the exact solution there solved by Newton
  /// from `twist` (num_tubes values, a previous solution's FKResult::twist: its
  /// branch, no branch search); the next solve() from q starts there without an
  /// evaluation. False (and no current point) when that solve fails.
  bool warm_start(const double* q, const double* twist);
  /// The twists of the current point (the exact solution at the last answer's
  /// joints): its branch, for warm_start. nullptr when there is none.
  const double* current_twist() const;
  const IKResult& last() const { return result_; }
  /// The state later warm solves continue from (ExactIKState), and back to it.
  void save(ExactIKState& state) const;
  void restore(const ExactIKState& state);
  /// Stability measure at last().q (NaN when not known).
  double last_stability() const { return stability_; }

  /// The anatomy the backbone keeps clear of (nullptr: none), its distances from
  /// the grid or exact (`clearance`'s `exact`; the grid must be built then).
  /// Throws std::invalid_argument as BackboneClearance does.
  void set_anatomy(std::shared_ptr<const Anatomy> anatomy, const ClearanceSettings& clearance = {});
  bool has_anatomy() const { return clearance_ != nullptr; }
  /// Changes ExactIKSettings::clearance (m, in [0, 0.05]; std::invalid_argument else).
  void set_clearance(double clearance);
  /// The clearance at last().q (clearance = +infinity without anatomy): its
  /// smallest value found and where.
  const ClearancePoint& last_clearance() const { return last_clearance_; }
  /// True: the task is the tip position alone (the tangent given to solve is
  /// ignored; three more joints are free for the null space).
  void set_position_only(bool position_only) { position_only_ = position_only; }
  bool position_only() const { return position_only_; }
  const NullSpaceReport& last_null_space() const { return null_report_; }

 private:
  struct Point;
  struct Problem;
  friend struct Problem;
  friend class ExactIKState;
  static FKSettings unloaded_settings(const LoadedFKSettings& s, bool cold_search = true);
  bool evaluate(const double* q, Point& out, const double* twist_guess);
  bool differentiate(Point& out);
  double secant_update(const Point& from, Point& to) const;
  void run(const Vec3& pd, const Vec3& td, const double* seed, int max_evaluations,
           IKResult& res, double start_us, bool secant);
  // ExactIKSettings::step_ahead: the seed one step ahead into `ahead`, or false.
  bool step_ahead(const double* seed, double* ahead) const;
  // The current point moved clear of the anatomy (at least clearance + a quarter
  // of the activation), within `max_evaluations`; false if it cannot be.
  bool move_clear(double* x, int max_evaluations, IKResult& res, double start_us);
  // Clearance rows of point `pt` on the step (at most `room`).
  void add_clearance_rows(SmallQP& qp, const Point& pt, int room) const;
  // The secondary objective h at a point (its three terms into `terms`), and its
  // gradient (the point differentiated; the stability's by differences).
  double objective(const Point& pt, double* terms) const;
  bool objective_gradient(Point& pt, double* grad, int& evaluations);
  void null_space(const Vec3& pd, const Vec3& td, double* x, IKResult& res, double start_us);
  double task_gamma() const { return position_only_ ? 0.0 : gamma_; }
  int task_dimension() const { return position_only_ ? 3 : 5; }
  // The stability measure of a solve: the FK result's (min over s of det X(s),
  // docs/stability.md; the same quantity as LoadedDerivatives::stability at zero load).
  static double stability_of(const FKResult& r) { return r.stability; }

  const Robot* robot_;
  ExactIKSettings settings_;
  double gamma_;
  LoadedForwardKinematics fk_;   // the derivative pass (zero load)
  ForwardKinematics shooting_;   // cold solves (unloaded shooting, faster; with the branch search)
  ForwardKinematics tracking_;   // warm solves: Newton on the guess's branch, no search
  std::unique_ptr<Point> current_, trial_, saved_;
  bool have_warm_ = false;  // current_ holds the last solution: its twists start the next solve
  std::unique_ptr<BackboneClearance> clearance_;
  ClearancePoint last_clearance_;
  ClearancePoint run_clearance_;  // of the last run()'s final point
  bool position_only_ = false;
  NullSpaceReport null_report_;
  IKResult result_;
  double stability_ = 0.0;
  double lo_[kMaxJoints], hi_[kMaxJoints];
  // ExactIKSettings::step_ahead: the last solve()'s answer and the one before, and
  // whether they are converged answers of consecutive solve() calls (saved and
  // restored with the rest of the state, ExactIKState).
  struct StepAhead {
    double answer[kMaxJoints] = {}, before[kMaxJoints] = {};
    bool answer_ok = false, ahead_ok = false;
  };
  StepAhead ahead_;
  IKClock* clock_;
};

}  // namespace ctrkit
