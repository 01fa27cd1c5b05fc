// One control cycle as a pure, clock-free step: given the cycle's time, the
// master command and the plant's measurement, it returns the actuator command,
// the force feedback, the slave tip, the safety flags and the telemetry record.
// It reads no clock, does no I/O, never blocks, never throws and allocates
// nothing, so that tests drive it with a fake clock (tests/cpp/control/).
//
// Each step:
//  1. the master command: the scripted trajectory at `time`, else the mailbox's;
//  2. safety on the command: none yet, older than the watchdog, not plausible;
//  3. the plant: lost, non-finite, not believed (plant_checks.hpp: beyond the
//     limits, absurd or inconsistent velocities, not following its commands);
//     the exact tip of the measured joints (FK),
//     checked for convergence (while the plant is lost, or its tip fails, the
//     slave tip and measured joints reported are the last known ones, those of
//     the start joints before any measurement, and the flag says why);
//     under the plant's tip load (PlantSettings::load:
//     a constant force, a contact plane) the loaded model's tip, warm-started
//     every cycle (tip_load.hpp);
//  4. if nothing holds: the IK stage (command_follower.hpp): rate limits, then
//     the IK (a CycleIK strategy) from the last desired joints; a failed,
//     out-of-workspace or out-of-domain answer holds;
//  5. joint PIDs on the measured joints toward the desired joints;
//  6. the force feedback gain * (slave - master) (the paper's law), or the
//     modelled tip load, or both (PlantSettings::load.feedback), plus with an
//     anatomy the virtual fixture's wall force (safety.hpp: wall_force),
//     saturated together, only while following; zero in any hold.
//
// With an anatomy (LoopSettings::anatomy) step 3 also measures the clearance of
// the measured joints' backbone (the unloaded exact model; under a tip load too)
// and holds below the scene's (kSafetyClearance), and the IK keeps the commanded
// joints clear (apply_anatomy; the virtual fixture: command_follower.hpp).
#pragma once

#include <cstdint>
#include <memory>

#include "ctrkit/control/command_follower.hpp"
#include "ctrkit/control/cycle_ik.hpp"
#include "ctrkit/control/loop_settings.hpp"
#include "ctrkit/control/pid.hpp"
#include "ctrkit/control/plant_checks.hpp"
#include "ctrkit/control/plant.hpp"
#include "ctrkit/control/safety_flags.hpp"
#include "ctrkit/control/simulated_plant.hpp"
#include "ctrkit/control/telemetry.hpp"
#include "ctrkit/control/trajectory.hpp"
#include "ctrkit/clearance.hpp"
#include "ctrkit/forward_kinematics.hpp"

namespace ctrkit::control {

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

class ControlCycle {
 public:
  /// Keeps references to `robot` and `ik`: they must outlive the cycle. Throws
  /// std::invalid_argument for bad settings, and for a tip load the robot cannot
  /// carry (tip_load.hpp: relative stiffness without load.stiffness_unit).
  ControlCycle(const Robot& robot, CycleIK& ik, LoopSettings settings, PlantSettings plant_settings);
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
  /// The measurement checks' state (what tripped), for reports between runs.
  const PlantChecks& plant_checks() const { return checks_; }

 private:
  void step_unguarded(const CycleInputs& in);

  const Robot& robot_;
  CycleIK& ik_;
  LoopSettings settings_;
  PlantSettings plant_settings_;  ///< the PID gains and the tip load
  ForwardKinematics fk_;
  std::unique_ptr<TipLoadModel> load_;  ///< the plant's tip load; null without one
  std::unique_ptr<BackboneClearance> clearance_;  ///< the measured joints'; null without an anatomy
  JointPid pid_[kMaxJoints];
  PlantChecks checks_;  ///< of every measurement (plant_checks.hpp)
  MasterTrajectory trajectory_;
  std::size_t cursor_ = 0;
  CycleOutputs out_;
  // State carried from cycle to cycle (the IK stage's in follower_).
  CommandFollower follower_;
  bool trajectory_done_ = true, fk_warm_ = false, clear_fk_warm_ = false;
  // The last slave tip and measured joints known (reported while the plant is lost).
  double last_p_[3] = {}, last_t_[3] = {0, 0, 1}, last_q_[kMaxJoints] = {};
};

}  // namespace ctrkit::control
