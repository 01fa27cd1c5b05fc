// What the loop checks of every measurement before it believes it: a motor
// driver may lie (a miscalibrated encoder, a driver that ignores its commands, a
// unit error in its velocities). Each check has its own safety flag, holds the
// robot and is latched until the next start, as a lost plant is:
//   joint_range      measured joints beyond the joint limits or the coupled
//                    limits by more than a tolerance (one cycle);
//   velocity         a measured velocity beyond the actuator's maximum
//                    (PlantSettings) times a margin (one cycle), or velocities
//                    whose integral over a window disagrees with the change of
//                    the measured positions;
//   following_error  a joint whose following error (commanded - measured) stayed
//                    beyond its bound for a whole window while the measured
//                    joint did not move and reported no speed (a stuck driver, a
//                    disabled amplifier, a motor off its encoder); a command that
//                    has just jumped away is not a fault until the window has
//                    passed, nor is a joint turning around (it reports speed) or
//                    one held at its stop (a joint limit).
// The first cycle that trips a check latches its flags; later ones add none: once
// the robot holds, what its joints do next (coasting, say) is not a new cause.
#pragma once

#include <cstdint>

#include "ctrkit/control/loop_settings.hpp"
#include "ctrkit/control/plant.hpp"
#include "ctrkit/control/simulated_plant.hpp"
#include "ctrkit/robot.hpp"

namespace ctrkit::control {

class PlantChecks {
 public:
  /// The bounds of settings.plant_checks; the actuators' maximum velocities and
  /// encoder resolutions from `plant_settings`. Keeps a reference to `robot`: it
  /// must outlive this.
  PlantChecks(const Robot& robot, const LoopSettings& settings, const PlantSettings& plant_settings);
  /// Before a run: nothing latched, windows empty.
  void reset();
  /// One cycle's measurement `m` (valid and finite: the caller checks that
  /// first) against the desired joints the actuators were last commanded to;
  /// returns the latched flags (kSafetyJointRange, kSafetyVelocity,
  /// kSafetyFollowingError). `time`: the loop's. Allocates nothing.
  std::uint32_t check(double time, const PlantState& m, const double* q_commanded) noexcept;
  std::uint32_t latched() const { return latched_; }
  /// The joint (index) and value that tripped the first latched flag, for the report.
  int tripped_joint() const { return tripped_joint_; }
  double tripped_value() const { return tripped_value_; }

 private:
  void trip(std::uint32_t flag, int joint, double value) noexcept;
  const Robot& robot_;
  PlantCheckSettings settings_;
  int n_, num_tubes_;
  double lo_[kMaxJoints] = {}, hi_[kMaxJoints] = {}, tolerance_[kMaxJoints] = {}, v_max_[kMaxJoints] = {},
         slack_[kMaxJoints] = {};
  // The velocity-consistency window: its start, and the velocities integrated since.
  bool window_open_ = false;
  double w_t0_ = 0.0, w_q0_[kMaxJoints] = {}, w_int_[kMaxJoints] = {}, prev_t_ = 0.0, prev_v_[kMaxJoints] = {};
  // The following check's history: the range (min, max) of the commanded and
  // measured joints and the smallest following error, in consecutive slots of a
  // window / (kSlots - 1) each; the window's are those of the last kSlots.
  static constexpr int kSlots = 9;
  struct Slot {
    double t0 = 0.0;
    double cmd_lo[kMaxJoints], cmd_hi[kMaxJoints], meas_lo[kMaxJoints], meas_hi[kMaxJoints], error_min[kMaxJoints],
        speed_max[kMaxJoints];
  };
  void open_slot(double time, const double* commanded, const PlantState& m) noexcept;
  Slot slots_[kSlots] = {};
  int slot_count_ = 0, current_ = 0;
  double error_bound_[kMaxJoints] = {}, move_[kMaxJoints] = {};
  std::uint32_t latched_ = 0, latched_before_ = 0;
  int tripped_joint_ = -1;
  double tripped_value_ = 0.0;
};

}  // namespace ctrkit::control
