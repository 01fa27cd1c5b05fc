// Forward kinematics from the joints: the two-point boundary-value problem.
//
// The joints fix each tube's angle at its proximal end; the moments vanish at the
// distal ends. We shoot on the unknown distal angles psi_2..psi_n (psi_1 = 0 by the
// rigid-rotation symmetry): each Newton iterate is one tip initial-value pass, and
// the residual is the mismatch of the input angles alpha_i(0). Its Jacobian comes
// from the variational equations integrated with the same RK4 steps (so it is the
// exact derivative of the discrete map), or from finite differences.
#pragma once

#include "ctrkit/tip_ivp.hpp"

namespace ctrkit {

enum class JacobianMethod { kVariational, kFiniteDifference };

struct FKSettings {
  IntegrationSettings integration;
  /// Converged when every input angle matches to this (rad).
  double tolerance = 1e-10;
  int max_iterations = 30;
  JacobianMethod jacobian = JacobianMethod::kVariational;
  /// Finite-difference step on psi (rad) for JacobianMethod::kFiniteDifference.
  double fd_step = 1e-7;
  /// A cold start (no twist guess) searches for the stable solution: a
  /// continuation from the aligned, untwisted robot, then Newton from the best
  /// points of a grid over the distal angles (stability.hpp, docs/stability.md).
  /// Where the energy is provably convex at the joints' translations
  /// (TipSolver::has_unique_solution: the solution is unique and stable for every
  /// rotation) the search is that one Newton solve, unless it fails to converge.
  /// false: one Newton solve from untwisted tubes (cheaper; the result is still
  /// classified stable or unstable).
  bool cold_search = true;
};

/// What a forward-kinematics solve found (docs/stability.md).
enum class FKStatus {
  kStable,        ///< converged; no conjugate point (stability > 0)
  kBistable,      ///< converged and stable; a cold start found other stable solutions too
  kUnstable,      ///< converged, but on an unstable branch (stability <= 0): the robot snaps
  kNotConverged,  ///< Newton did not meet the tolerance
};

/// "stable", "bistable", "unstable", "not_converged".
const char* to_string(FKStatus status);

struct FKResult {
  /// Tip frame in the base frame (g0): the tip tube's material frame; z = tangent.
  Transform tip;
  bool converged = false;
  int iterations = 0;   ///< Newton steps that led to this solution (a cold search's other seeds: passes)
  int passes = 0;       ///< tip initial-value passes, all seeds (cost measure)
  double residual = 0;  ///< max |alpha_i(0) - alpha_i,joint| at the end, rad
  /// Twist of each tube, theta_i(d_i) - theta_i(distal end), rad: the warm-start state.
  double twist[kMaxTubes] = {};
  /// Angle of each tube at its distal end in the base frame, rad.
  double distal_angle[kMaxTubes] = {};
  /// Rigid rotation c = theta_1,joint - theta_1(0) of the reduced solution.
  double rotation = 0.0;
  /// Elastic stability measure (stability.hpp): min over s of det X(s) of the
  /// Jacobi fields, 1 for torsionally uncoupled tubes, > 0 stable, <= 0 past a
  /// conjugate point (the solution snaps away under any disturbance).
  double stability = 0.0;
  /// Arc length of that minimum, m.
  double stability_s = 0.0;
  /// converged && stability > 0.
  bool stable = false;
  FKStatus status = FKStatus::kNotConverged;
  /// Distinct stable solutions a cold search found (0: none, 2 or more: bistable);
  /// -1 when no search ran (warm start, or cold_search off).
  int stable_branches = -1;
  Vec3 position() const { return tip.p; }
  Vec3 tangent() const { return tip.R.col(2); }
};

/// Newton shooting solver; reuse one object for a sequence of configurations.
/// solve() allocates nothing.
class ForwardKinematics {
 public:
  explicit ForwardKinematics(const Robot& robot, FKSettings settings = {});

  const Robot& robot() const { return tips_.robot(); }
  const FKSettings& settings() const { return settings_; }

  /// Solves for joint vector q (num_joints values). `twist_guess` (num_tubes
  /// values) starts Newton from a previous solution (warm: follows the branch of
  /// the guess; when Newton fails there, e.g. past the end of the branch, the
  /// cold search runs); nullptr is a cold start, which searches for the stable
  /// solution (FKSettings::cold_search). Allocates nothing. Either way the result
  /// carries the stability measure and a status. Throws InputError for
  /// non-finite joints.
  const FKResult& solve(const double* q, const double* twist_guess = nullptr);
  /// Solves starting from the last solution's twists.
  const FKResult& solve_warm(const double* q) { return solve(q, last_.twist); }
  const FKResult& last() const { return last_; }
  /// The tip solver holding the segments and the distal angles of the last solve.
  const TipSolver& tip_solver() const { return tips_; }
  /// Distal angles psi (relative, psi_1 = 0) of the last solve.
  const double* psi() const { return psi_; }

 private:
  /// `final`: the pass also computes the backbone and the Jacobi fields (the
  /// final pass's outputs), for a trial that is likely to converge.
  void evaluate(const double* psi, double* residual, double* jacobian, bool final = false);
  /// Newton from psi (in place) on the current targets; true when converged.
  /// max_iterations < 0: the settings' limit.
  bool newton(double* psi, double* residual_max, int max_iterations = -1);
  /// Cold start: sets psi_ and last_.converged / stable_branches (src/stability.cpp).
  void cold_start();
  FKSettings settings_;
  TipSolver tips_;
  FKResult last_;
  TipSolution sol_;
  /// sol_ holds the final pass's outputs at final_psi_ (the last trial converged).
  bool final_ready_ = false;
  double final_psi_[kMaxTubes] = {};
  double psi_[kMaxTubes] = {};
  double target_[kMaxTubes] = {};
  /// TipSolver::has_unique_solution at unique_offsets_, once unique_known_.
  bool unique_ = false, unique_known_ = false;
  double unique_offsets_[kMaxTubes] = {};
};

/// One row of solve_along_path.
struct PathTip {
  double position[3] = {}, tangent[3] = {0, 0, 1};
  double twist[kMaxTubes] = {};  ///< the branch there (FKResult::twist)
  double stability = 0.0;        ///< FKResult::stability
  bool converged = false;
};

/// The exact tips along a joint path (rows x num_joints values) on one branch,
/// as the loop's IK follows a path: row 0 by Newton from `twist0` (num_tubes
/// values; nullptr: a cold solve, with the branch search), each next row by
/// Newton from the previous row's solution with no branch search, so that where
/// the robot is bistable the tips stay on the branch the path starts on. After a
/// row that does not converge the next starts cold. Throws std::invalid_argument
/// for non-finite joints.
void solve_along_path(const Robot& robot, const double* q, std::size_t rows, const double* twist0, PathTip* out);

}  // namespace ctrkit
