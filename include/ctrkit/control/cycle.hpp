// One control cycle as a pure, clock-free step: given the cycle's time, the
// master command and the plant's measurement, it returns the actuator command,
// the force feedback, the slave tip, the safety flags and the telemetry record.
// It reads no clock, does no I/O, never blocks, never throws and allocates
// nothing, so that tests drive it with a fake clock (tests/cpp/control/).
//
// Each step:
//  1. the master command: the scripted trajectory at `time`, else the mailbox's;
//  2. safety on the command: none yet, older than the watchdog, not plausible;
//  3. the plant: lost, non-finite; the exact tip of the measured joints (FK),
//     checked for convergence (while the plant is lost, or its tip fails, the
//     slave tip and measured joints reported are the last known ones, those of
//     the start joints before any measurement, and the flag says why);
//     under the plant's tip load (PlantSettings::load:
//     a constant force, a contact plane) the loaded model's tip, warm-started
//     every cycle (tip_load.hpp);
//  4. if nothing holds: rate limits, then the IK (a CycleIK strategy) from the
//     last desired joints; a failed or out-of-workspace IK holds;
//  5. joint PIDs on the measured joints toward the desired joints;
//  6. the force feedback gain * (slave - master) (the paper's law), or the
//     modelled tip load, or both (PlantSettings::load.feedback), saturated, only
//     while following; zero in any hold.
#pragma once

#include <cstdint>
#include <memory>

#include "ctrkit/control/cycle_ik.hpp"
#include "ctrkit/control/pid.hpp"
#include "ctrkit/control/plant.hpp"
#include "ctrkit/control/safety_flags.hpp"
#include "ctrkit/control/simulated_plant.hpp"
#include "ctrkit/control/telemetry.hpp"
#include "ctrkit/control/trajectory.hpp"
#include "ctrkit/forward_kinematics.hpp"

namespace ctrkit {

struct LoopSettings {
  double rate_hz = 1000.0;
  double watchdog_s = 0.05;
  double max_tip_speed = 0.2;         ///< m/s: commands jumping faster are approached at this speed
  double max_tangent_rate = 3.0;      ///< rad/s
  double workspace_tolerance = 2e-3;  ///< m: IK error above this counts as out of the workspace
  double max_command_distance = 1.0;  ///< m from the base: farther commands are refused as implausible
  double force_gain = 200.0;          ///< N/m: force feedback = gain * (slave - master), saturated
  double force_limit = 3.0;           ///< N
  double ik_budget_us = 300.0;        ///< per cycle
  int ik_max_iterations = 8;
  int fk_max_iterations = 30;         ///< Newton steps of the slave tip (exact model)
  double plant_timeout_s = 0.02;      ///< an external plant silent this long is lost
  bool request_realtime = true;       ///< ask for SCHED_FIFO and locked memory
};

/// Throws std::invalid_argument naming the field.
void validate(const LoopSettings& settings);

/// A master command as the loop's mailbox holds it.
struct MasterCommand {
  double p[3] = {}, t[3] = {0, 0, 1};
  double time = 0.0;     ///< loop time it was written, s
  bool present = false;  ///< false: no command since the loop started
};

struct CycleInputs {
  double time = 0.0;            ///< s since start
  MasterCommand command;        ///< the newest command read
  bool mailbox_busy = false;    ///< the read gave up (bounded retries): `command` is the previous one
  PlantState plant;
};

struct CycleOutputs {
  ActuatorCommand actuator;
  double force[3] = {};
  double slave_p[3] = {}, slave_t[3] = {0, 0, 1};
  std::uint32_t safety = 0;
  bool trajectory_done = true;  ///< the scripted trajectory (if any) has ended
  Telemetry record;             ///< all but cycle, lateness_us and cycle_us (the thread's)
};

/// Step 4 of a cycle, the loop's IK stage, with the state it carries from cycle
/// to cycle (the desired joints, the last followed target): the master command
/// rate-limited from the last target (max_tip_speed, max_tangent_rate), the IK
/// (a CycleIK strategy) from the desired joints within a budget, and the holds (a
/// failed IK, an answer more than workspace_tolerance off, one outside the
/// strategy's domain: the desired joints and the target stay). ControlCycle runs
/// it every cycle; the bead task's planner runs the same code over a planned move
/// (simulate_following) with a budget in evaluations only, so that the move it
/// keeps is the one the loop's IK follows. Allocates nothing.
class CommandFollower {
 public:
  /// Keeps references to `robot` and `ik`: they must outlive this.
  CommandFollower(const Robot& robot, CycleIK& ik, const LoopSettings& settings)
      : robot_(robot), ik_(ik), settings_(settings) {}
  /// Desired joints q (num_joints values), no target yet.
  void reset(const double* q);
  /// One cycle's command (mp, mt: position, tangent) within `budget`; returns the
  /// flags raised (rate_limited, ik_failed, workspace, out_of_domain). `result`:
  /// the IK's answer, valid until the next call.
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

/// One simulated cycle of simulate_following.
struct FollowRecord {
  double q_desired[kMaxJoints] = {};
  double target_p[3] = {}, target_t[3] = {0, 0, 1};
  double position_error = 0.0;  ///< the IK answer's, m
  double angle_error = 0.0;     ///< rad
  int evaluations = 0;          ///< the IK's (exact: FK solves and Jacobian passes; model: evaluations)
  int iterations = 0;
  int status = 0;               ///< IKStatus
  std::uint32_t safety = 0;     ///< CommandFollower::follow's flags
};

/// The loop's IK stage (CommandFollower) over `count` commands (count x 6:
/// position, tangent; one a cycle at settings.rate_hz) from desired joints q0,
/// cycle r with a budget of max_evaluations[r] evaluations and no clock (so the
/// result is repeatable: the loop's clock cuts its IK at a varying number of
/// evaluations, which a planner covers by several such sequences). `out`: count
/// records. The planner's simulation of a move.
void simulate_following(const Robot& robot, CycleIK& ik, const LoopSettings& settings, const int* max_evaluations,
                        const double* commands, std::size_t count, const double* q0, FollowRecord* out);

class ControlCycle {
 public:
  /// Keeps references to `robot` and `ik`: they must outlive the cycle. Throws
  /// std::invalid_argument for bad settings, and for a tip load the robot cannot
  /// carry (tip_load.hpp: relative stiffness without load.stiffness_unit).
  ControlCycle(const Robot& robot, CycleIK& ik, LoopSettings settings, PlantSettings gains);
  ~ControlCycle();
  /// Before a run (not real-time): start from joints `q` (held until a command
  /// comes), forget targets and integrals, rewind the trajectory.
  void reset(const double* q);
  /// Replaces the scripted trajectory (empty: follow the mailbox); then reset().
  void set_trajectory(MasterTrajectory trajectory);
  const MasterTrajectory& trajectory() const { return trajectory_; }
  /// The step; see the file comment. The result stays valid until the next call.
  const CycleOutputs& step(const CycleInputs& in) noexcept;
  const LoopSettings& settings() const { return settings_; }
  const Robot& robot() const { return robot_; }

 private:
  void step_unguarded(const CycleInputs& in);

  const Robot& robot_;
  CycleIK& ik_;
  LoopSettings settings_;
  PlantSettings gains_;
  ForwardKinematics fk_;
  std::unique_ptr<TipLoadModel> load_;  ///< the plant's tip load; null without one
  JointPid pid_[kMaxJoints];
  MasterTrajectory trajectory_;
  std::size_t cursor_ = 0;
  CycleOutputs out_;
  // State carried from cycle to cycle (the IK stage's in follower_).
  CommandFollower follower_;
  bool trajectory_done_ = true, fk_warm_ = false;
  // The last slave tip and measured joints known (reported while the plant is lost).
  double last_p_[3] = {}, last_t_[3] = {0, 0, 1}, last_q_[kMaxJoints] = {};
};

}  // namespace ctrkit
