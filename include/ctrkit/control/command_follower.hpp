// The loop's IK stage (step 4 of a cycle, cycle.hpp) as a piece of its own, with
// the state it carries from cycle to cycle: the master command rate-limited from
// the last followed target, the IK (a CycleIK strategy) from the desired joints
// within a budget, and the holds. ControlCycle runs it every cycle; a planner
// runs the very same code without a clock (FollowerSimulation), so that a move
// it keeps is one the loop's IK follows.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "ctrkit/control/cycle_ik.hpp"
#include "ctrkit/control/loop_settings.hpp"
#include "ctrkit/robot.hpp"
#include "ctrkit/tip_model.hpp"

namespace ctrkit::control {

/// The master command (mp, mt) rate-limited from the last target
/// (max_tip_speed, max_tangent_rate), the IK from the desired joints, and the
/// holds: a failed IK (ik_failed), an answer not clear of the anatomy (clearance),
/// one more than workspace_tolerance off (workspace) unless it is at the anatomy's
/// wall (then it is commanded: the virtual fixture, flag fixture), one outside the
/// strategy's domain (out_of_domain) leave the desired joints and the target as
/// they were. With LoopSettings::anatomy the strategy must keep the clearance
/// (CycleIK::set_anatomy: FollowerSimulation and ControlCycle set it). Allocates nothing.
class CommandFollower {
 public:
  /// Keeps references to `robot` and `ik`: they must outlive this.
  CommandFollower(const Robot& robot, CycleIK& ik, const LoopSettings& settings)
      : robot_(robot), ik_(ik), settings_(settings) {}
  /// Desired joints q (num_joints values), no target yet.
  void reset(const double* q);
  /// One cycle's command (position mp, tangent mt) within `budget`; returns the
  /// flags raised (rate_limited and the kSafetyFollowerHolds). `result`: the IK's
  /// answer, valid until the next call.
  std::uint32_t follow(const double* mp, const double* mt, const IKBudget& budget, const IKResult*& result);
  const double* q_desired() const { return q_des_; }
  const double* target_position() const { return target_p_; }
  const double* target_tangent() const { return target_t_; }
  CycleIK& ik() { return ik_; }
  /// The state carried from cycle to cycle (not the IK's): a copy for another follower.
  void copy_state_from(const CommandFollower& other);

 private:
  const Robot& robot_;
  CycleIK& ik_;
  LoopSettings settings_;
  double q_des_[kMaxJoints] = {}, target_p_[3] = {}, target_t_[3] = {0, 0, 1};
  bool have_target_ = false;
};

/// Makes `ik` keep settings.anatomy's clearance plus its command margin
/// (CycleIK::set_anatomy; nothing without an anatomy). Throws std::invalid_argument
/// for a strategy that cannot.
void apply_anatomy(CycleIK& ik, const LoopSettings& settings);

/// One simulated cycle of the IK stage.
struct FollowRecord {
  double q_desired[kMaxJoints] = {};
  double target_p[3] = {}, target_t[3] = {0, 0, 1};
  double position_error = 0.0;  ///< the IK answer's, m
  double angle_error = 0.0;     ///< rad
  int evaluations = 0;          ///< the IK's (IKBudget::max_evaluations counts these)
  int iterations = 0;
  int status = 0;               ///< IKStatus
  std::uint32_t safety = 0;     ///< CommandFollower::follow's flags
  double clearance = 0.0;       ///< the IK answer's clearance from the anatomy, m (NaN without one)
};

/// The loop's IK stage with the loop's own strategy (ExactCycleIK with its
/// default settings, or ModelCycleIK on a fitted model) and no clock: a budget
/// in evaluations only, so that runs repeat exactly. The loop's clock cuts its
/// IK at a varying number of evaluations; a planner covers that by running a
/// move once per budget sequence. Each run continues from where the last ended,
/// as the loop carries its state from cycle to cycle; a copy (the copy
/// constructor) forks it: the same next cycles. Not thread-safe: one caller.
class FollowerSimulation {
 public:
  /// The exact IK's stage from desired joints q0 (its first cycle cold, as the
  /// loop's). Keeps a reference to `robot`: it must outlive this.
  FollowerSimulation(const Robot& robot, const LoopSettings& settings, const double* q0);
  /// The fitted model's stage. Keeps a reference to `model`.
  FollowerSimulation(const TipModel& model, const LoopSettings& settings, const double* q0);
  FollowerSimulation(const FollowerSimulation& other);
  FollowerSimulation& operator=(const FollowerSimulation&) = delete;
  ~FollowerSimulation();

  /// The exact IK's next cycle from the current desired joints starts on the
  /// branch of `twist` (num_tubes values, a previous solution's), as when the
  /// loop arrives there; false if there is no exact solution on it (or on a
  /// fitted model, which has no branches).
  bool warm_start(const double* twist);
  /// `count` commands (count x 6: position, tangent), one a cycle, cycle r within
  /// max_evaluations[r] evaluations (each in [1, 100000], else
  /// std::invalid_argument before any cycle runs); `out`: count records.
  void run(const int* max_evaluations, const double* commands, std::size_t count, FollowRecord* out);
  /// The exact IK's branch at its current point (num_tubes twists), nullptr
  /// without one or on a fitted model.
  const double* twist() const;
  const double* q_desired() const { return follower_->q_desired(); }
  const Robot& robot() const { return robot_; }

 private:
  const Robot& robot_;
  const TipModel* model_ = nullptr;
  LoopSettings settings_;
  std::unique_ptr<ExactCycleIK> exact_;
  std::unique_ptr<ModelCycleIK> fitted_;
  std::unique_ptr<CommandFollower> follower_;
};

/// The loop's IK stage with any strategy over `count` commands from desired
/// joints q0 (one run of a fresh FollowerSimulation, for a caller's own IK).
void simulate_following(const Robot& robot, CycleIK& ik, const LoopSettings& settings, const int* max_evaluations,
                        const double* commands, std::size_t count, const double* q0, FollowRecord* out);

}  // namespace ctrkit::control
