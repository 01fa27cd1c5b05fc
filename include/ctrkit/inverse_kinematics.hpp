// Real-time inverse kinematics (paper III.B, eq. 9-10): given a desired tip
// position and tangent (roll free), find joints by damped Gauss-Newton
// (Levenberg-Marquardt) on the error vector
//   d = [p - p_des;  gamma * phi * (t x t_des) / |t x t_des|],  phi = angle(t, t_des)
// with the analytic Jacobian of the real-time model. Every iterate respects the
// translation limits (a projected, active-set step); a step is taken only if it
// lowers |d|, so the error never increases; the seed is the previous cycle's
// solution, so rotations never jump by 2 pi and the branch is kept.
//
// ExactRefinement finishes on the exact boundary-value model: the same damped
// Newton method in the coordinates of the tip initial-value solve (theta_1,
// distal angles psi_2..n, translations), where each evaluation is one pass and
// the joint rotations follow as theta_i = theta_1 + alpha_i(psi).
#pragma once

#include "ctrkit/small_matrix.hpp"
#include "ctrkit/tip_model.hpp"
#include "ctrkit/tip_ivp.hpp"

namespace ctrkit {

enum class IKStatus {
  kConverged,    ///< within both tolerances
  kBudget,       ///< iteration or time budget spent; the best iterate so far
  kUnreachable,  ///< no step lowers the error (or the error stalls): the closest reachable point, locally
  kInvalid,      ///< the target or seed was not usable (NaN, zero tangent, wrong size)
};

const char* to_string(IKStatus s);

/// A monotonic time source for the IK budgets, in microseconds. The default
/// (steady_ik_clock) reads std::chrono::steady_clock; tests inject a fake one
/// (set_clock) so that a time budget is tested without the wall clock.
class IKClock {
 public:
  virtual ~IKClock() = default;
  virtual double now_us() = 0;
};
/// The default clock (std::chrono::steady_clock); shared, stateless.
IKClock& steady_ik_clock();

/// What both IKs (the model's and the exact one) share: the error of paper eq.
/// 9-10, the Levenberg-Marquardt damping, the trust region and the time budget
/// (one LM core, internal: src/detail/levenberg_marquardt.hpp).
struct LMSettings {
  /// Tangent-error scale (m/rad, eq. 10); 0: the robot's ik_gamma, else 180 mm / pi.
  double gamma = 0.0;
  double position_tolerance = 1e-6;  ///< m
  double angle_tolerance = 1e-5;     ///< rad
  /// Wall-clock budget per call in microseconds, checked before every evaluation; 0: none.
  double max_microseconds = 0.0;
  double initial_damping = 1e-4;  ///< Levenberg-Marquardt lambda, relative to diag(J^T J)
  /// Largest change per iteration (a trust region: far from the solution the
  /// linear model is not to be trusted further), rad and m.
  double max_rotation_step = 0.5;
  double max_translation_step = 0.01;
};

/// The model IK's settings: LMSettings and its budget in accepted steps.
struct IKSettings : LMSettings {
  int max_iterations = 50;
  /// Tolerances of ExactRefinement (tighter: it removes the approximation error).
  double exact_position_tolerance = 1e-7;  ///< m
  double exact_angle_tolerance = 1e-7;     ///< rad
};

struct IKResult {
  double q[kMaxJoints] = {};
  IKStatus status = IKStatus::kInvalid;
  int iterations = 0;           ///< accepted steps (a solve with restarts: over all its starts)
  int evaluations = 0;          ///< model evaluations (cost measure; with restarts: over all starts)
  int jacobians = 0;            ///< exact IK: analytic Jacobian passes among the evaluations
  double position_error = 0.0;  ///< m, |p - p_des| at q
  double angle_error = 0.0;     ///< rad, angle(t, t_des) at q
  Vec3 position = Vec3::Zero();
  Vec3 tangent = Vec3::UnitZ();
  double microseconds = 0.0;
};

/// Damped Gauss-Newton on the real-time model. solve() allocates nothing.
class InverseKinematics {
 public:
  explicit InverseKinematics(const TipModel& model, IKSettings settings = {});
  const IKSettings& settings() const { return settings_; }
  double gamma() const { return gamma_; }
  const TipModel& model() const { return eval_.model(); }
  /// Changes the iteration and time budgets of later calls (the control loop's
  /// per-cycle budget, control/cycle_ik.hpp). Values as in IKSettings.
  void set_budget(int max_iterations, double max_microseconds) {
    settings_.max_iterations = max_iterations;
    settings_.max_microseconds = max_microseconds;
  }
  /// The clock of the time budget (nullptr: steady_ik_clock()); must outlive this.
  void set_clock(IKClock* clock) { clock_ = clock != nullptr ? clock : &steady_ik_clock(); }
  /// `seed`: num_joints values (the previous cycle's solution).
  const IKResult& solve(const Vec3& position, const Vec3& tangent, const double* seed);
  /// Without a previous solution: rotates and translates `home` rigidly (eq. 6)
  /// toward the target, then solves; if that stalls, restarts from the home with
  /// the relative angles turned by pi, within the same iteration budget.
  const IKResult& solve_cold(const Vec3& position, const Vec3& tangent, const double* home);
  const IKResult& last() const { return result_; }

 private:
  TipModelEvaluator eval_;
  IKSettings settings_;
  double gamma_;
  IKResult result_;
  IKClock* clock_;
  double lo_[kMaxJoints], hi_[kMaxJoints];  // the joint limits narrowed to the model's domain
  // With a translation map the domain is a box in u = A (d - d0), not in the joints:
  // its faces as rows a . q >= b of every step's QP.
  struct DomainRows {
    int count = 0;
    double a[2 * kMaxTubes][kMaxJoints] = {};
    double b[2 * kMaxTubes] = {};
  } rows_;
};

/// Damped Newton on the exact model, warm-started by an approximate solution.
class ExactRefinement {
 public:
  explicit ExactRefinement(const Robot& robot, IKSettings settings = {},
                           IntegrationSettings integration = {});
  /// `seed`: joints near the solution (e.g. the real-time model's).
  const IKResult& solve(const Vec3& position, const Vec3& tangent, const double* seed);
  /// The clock of the time budget (nullptr: steady_ik_clock()); must outlive this.
  void set_clock(IKClock* clock) { clock_ = clock != nullptr ? clock : &steady_ik_clock(); }

 private:
  const Robot* robot_;
  IKSettings settings_;
  IntegrationSettings integration_;
  double gamma_;
  IKResult result_;
  IKClock* clock_;
};

}  // namespace ctrkit
