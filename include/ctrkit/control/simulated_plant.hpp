// The simulated robot: per joint a mass driven by an acceleration command
// through acceleration and velocity limits, with viscous and Coulomb friction,
// hard stops at the joint limits and a quantized encoder. Also the settings of
// each joint's PID (plant files, docs/plant-format.md).
#pragma once

#include <limits>
#include <vector>

#include "ctrkit/control/plant.hpp"
#include "ctrkit/control/tip_load.hpp"
#include "ctrkit/robot.hpp"

namespace ctrkit::control {

struct ActuatorSettings {
  double max_velocity = 10.0;       ///< rad/s or m/s
  double max_acceleration = 200.0;  ///< rad/s^2 or m/s^2 (also the PID's output limit)
  double viscous = 2.0;             ///< 1/s (acceleration per unit velocity)
  double coulomb = 0.05;            ///< rad/s^2 or m/s^2
  double encoder_resolution = 1e-4; ///< rad or m per count
  // PID on the position error, output an acceleration command.
  double kp = 1421.0;  ///< 1/s^2: natural frequency 2 pi 6 Hz
  double ki = 2000.0;  ///< 1/s^3
  double kd = 53.0;    ///< 1/s: damping ratio 0.7
};

struct PlantSettings {
  ActuatorSettings rotation;
  ActuatorSettings translation = {0.1, 4.0, 2.0, 0.001, 1e-6, 1421.0, 2000.0, 53.0};
  /// A load on the tip (none by default): the loop's exact model of the
  /// measured joints solves the robot under it (tip_load.hpp). The stages are
  /// stiff: the load does not move the joints.
  TipLoadSettings load;
  const ActuatorSettings& joint(const Robot& robot, int j) const {
    return j < robot.num_tubes() ? rotation : translation;
  }
};

/// Throws std::invalid_argument naming the field when a value is negative or
/// not finite, or a limit is zero.
void validate(const PlantSettings& settings);

/// The dynamics alone (used by SimulatedPlant and by the example driver).
class SimulatedJoints {
 public:
  SimulatedJoints(const Robot& robot, PlantSettings settings);
  int num_joints() const { return n_; }
  void reset(const double* q);
  /// Applies an acceleration command per joint for dt seconds (non-finite
  /// commands count as zero: the joint coasts under friction).
  void step(const double* accel_command, double dt) noexcept;
  const double* position() const { return x_; }
  const double* velocity() const { return v_; }
  /// Encoder readings (quantized positions).
  void measured(double* q) const noexcept;

 private:
  int n_, num_tubes_;
  PlantSettings settings_;
  double x_[kMaxJoints] = {}, v_[kMaxJoints] = {}, lo_[kMaxJoints] = {}, hi_[kMaxJoints] = {};
  // The robot's coupled limits (carriage spacing, distal extension): stops between
  // carriages, as the joint limits are stops of each.
  std::vector<CoupledConstraint> coupled_;
};

/// The simulated joints as the loop's plant. The joints move in loop time: write()
/// applies the command for dt, and a read() at a later time than the motion has
/// reached (the loop skipped cycles it was late for) first runs the last command on
/// to it, in steps of at most kMaxSimulatedStep, as motors keep executing their last
/// command while the controller stalls. So each sample's time stamp is the time of
/// its positions and velocities, which the loop's velocity check compares.
class SimulatedPlant final : public Plant {
 public:
  /// Longest integration step of the simulated joints, s.
  static constexpr double kMaxSimulatedStep = 1e-3;
  SimulatedPlant(const Robot& robot, PlantSettings settings) : joints_(robot, settings) {}
  int num_joints() const override { return joints_.num_joints(); }
  void prepare(const double* q0, double timeout_s, double* q_now) override;
  void read(double time, PlantState& out) override;
  void write(double time, double dt, const ActuatorCommand& command) override;
  const SimulatedJoints& joints() const { return joints_; }

 private:
  // Runs the joints for `duration` s under `acceleration`, in steps of at most kMaxSimulatedStep.
  void advance(const double* acceleration, double duration) noexcept;
  SimulatedJoints joints_;
  double time_ = std::numeric_limits<double>::quiet_NaN();  // loop time the motion has reached (NaN: not yet known)
  double acceleration_[kMaxJoints] = {};  // the last command's
};

}  // namespace ctrkit::control
