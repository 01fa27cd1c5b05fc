// One robot against a task (the evaluation of one design in a design study,
// docs/design-format.md): how stable it is over its joint space, and which
// targets it reaches with a stable configuration, in two batched calls.
//
// survey(): the stability measure (stability.hpp) of the equilibria on a grid of
// distal angles at each sampled translation vector: one tip pass with the Jacobi
// fields each, no root finding. Every rotation of the tubes is some point of the
// distal-angle torus, so at a translation vector the grid samples every branch;
// the minimum over all of them is the robot's worst stability margin, and a
// positive minimum means no sampled rotation can snap. The equilibria whose
// measure is at least the margin are kept as IK seeds: each is an exact solution
// (joints theta = alpha(psi), translations; its twists start Newton on that
// branch), with its tip.
//
// reach(): for each target the seeds nearest to it, each turned rigidly about
// the base z axis to the target's azimuth (turning every tube together turns the
// robot rigidly, docs/design.md), start the exact IK (exact_ik.hpp) with the
// stability margin as its min_stability, so every accepted iterate, and the
// answer, keeps the margin. A target is reached when the IK's answer is within
// the position tolerance and its tangent within the target's tolerance: the
// angle tolerance for a target with a tangent, a cone's half-angle for a target
// with a cone (then, if the axis itself is not reached, solved again with the
// tangent weighted 1000 times less: the position first, the tangent left free
// inside the cone), any tangent for a position-only target (cone >= pi).
//
// Not a real-time path: survey() keeps its seeds in a vector (reserved once a call).
#pragma once

#include <memory>
#include <vector>

#include "ctrkit/exact_ik.hpp"
#include "ctrkit/tip_ivp.hpp"

namespace ctrkit {

/// A target: a tip position and, unless the cone is >= pi, a tangent.
struct ReachTarget {
  Vec3 position = Vec3::Zero();
  Vec3 tangent = Vec3::UnitZ();  ///< any length > 0; ignored with cone >= pi
  /// Half-angle (rad) of the cone of accepted tangents around `tangent`; NaN:
  /// ReachSettings::angle_tolerance (the tangent itself); >= pi: any tangent.
  double cone = std::numeric_limits<double>::quiet_NaN();
};

struct ReachSettings {
  /// The exact IK of every try (its min_stability is set to `stability_margin`,
  /// its tolerances to the ones below).
  ExactIKSettings ik;
  double stability_margin = 0.1;     ///< seeds and every IK iterate keep at least this measure
  /// m: reached when the IK's answer is this close (the default: the IK converged on it, not
  /// a closest point at the workspace's edge)
  double position_tolerance = 1e-6;
  double angle_tolerance = 1e-5;     ///< rad: ... and its tangent this close (targets without a cone)
  int seeds_per_target = 4;          ///< IK starts a target gets at most (nearest seeds first)
  /// Tangent weight of the second solve of a cone target (relative to gamma).
  double cone_gamma_scale = 1e-3;
};

/// What survey() found.
struct StabilitySurvey {
  double min_stability = 1.0;  ///< min of the measure over every equilibrium solved
  int equilibria = 0;          ///< tip passes (translation samples x distal-angle points)
  int seeds = 0;               ///< of them with measure >= the margin: the IK seeds
  double microseconds = 0.0;
};

/// One target's outcome.
struct ReachOutcome {
  bool reached = false;
  double q[kMaxJoints] = {};  ///< the best answer's joints (reached: a stable configuration at the target)
  double position_error = 0.0;  ///< m, of the best answer (NaN: no try produced an answer)
  double angle_error = 0.0;     ///< rad, to the target's tangent (or cone axis)
  double stability = 0.0;       ///< measure at q
  int tries = 0;                ///< IK solves run
  int evaluations = 0;          ///< exact FK evaluations over all tries (the cost)
  double microseconds = 0.0;
};

class TaskReach {
 public:
  explicit TaskReach(const Robot& robot, ReachSettings settings = {});
  ~TaskReach();
  TaskReach(const TaskReach&) = delete;
  TaskReach& operator=(const TaskReach&) = delete;

  const Robot& robot() const { return *robot_; }
  const ReachSettings& settings() const { return settings_; }

  /// The measure at `num_translations` translation vectors (rows of
  /// `translations`, num_joints - num_tubes values each, inside the limits) times
  /// `num_psi` distal-angle points (rows of `psi`, num_tubes - 1 values: tubes 2..n
  /// relative to tube 1). Replaces the seeds of an earlier survey.
  const StabilitySurvey& survey(const double* translations, int num_translations, const double* psi,
                                int num_psi);
  /// Each of `count` targets from the survey's seeds (none: from the robot's home,
  /// the exact IK's cold start); out[k] for targets[k].
  void reach(const ReachTarget* targets, int count, ReachOutcome* out);

 private:
  struct Seed;
  bool accept(const ReachTarget& target, const IKResult& r) const;
  const Robot* robot_;
  ReachSettings settings_;
  ExactIK axis_;   // the target's tangent at the robot's gamma
  ExactIK loose_;  // cones, any tangent: gamma times cone_gamma_scale, done once the position is
  TipSolver tips_;
  std::vector<Seed> seeds_;
  std::vector<std::pair<double, int>> order_;
  StabilitySurvey survey_;
};

}  // namespace ctrkit
