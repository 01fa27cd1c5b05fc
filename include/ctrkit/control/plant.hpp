// What the loop drives: an abstract plant. The loop thread reads the latest
// measurement before each cycle's step and writes the actuator command after
// it; neither call may block, allocate or take long. Implementations: the
// simulated robot (simulated_plant.hpp) and an external motor-driver process
// over UDP (external_plant.hpp, docs/actuator-protocol.md).
#pragma once

#include <cstdint>

#include "ctrkit/small_matrix.hpp"

namespace ctrkit::control {

struct PlantState {
  double q[kMaxJoints] = {};  ///< measured joint positions, rad and m
  double v[kMaxJoints] = {};  ///< measured joint velocities, rad/s and m/s
  /// A measurement that passed the plant's checks and is recent enough; false
  /// when the plant is lost (or its driver reports a fault): the loop holds.
  bool valid = false;
  double age_s = 0.0;  ///< how old the measurement is, s (0: taken this cycle)
  /// When it was taken on the plant's own clock (the one its motors run by), s:
  /// the time base of the check that velocities agree with positions. A
  /// simulated plant gives the loop's time, an external one its driver's stamp.
  double sample_time_s = 0.0;
  bool fresh = true;  ///< a new measurement since the last read (false: the same one again)
};

struct ActuatorCommand {
  double q_desired[kMaxJoints] = {};     ///< the loop's desired joints (for a driver's own servo)
  double acceleration[kMaxJoints] = {};  ///< the loop's PID output, rad/s^2 and m/s^2
  bool hold = true;                      ///< the loop is holding (any hold flag): a driver may brake
  std::uint32_t safety = 0;              ///< the cycle's safety flags
};

class Plant {
 public:
  virtual ~Plant() = default;
  virtual int num_joints() const = 0;
  /// Before the loop thread starts (may block, may throw std::runtime_error):
  /// bring the plant to a known state. A simulated plant starts at `q0`; an
  /// external one waits up to `timeout_s` for its driver. Returns the joints
  /// the plant is at (num_joints values into `q_now`).
  virtual void prepare(const double* q0, double timeout_s, double* q_now) = 0;
  /// Loop thread, each cycle before the step, at loop time `time` (s).
  virtual void read(double time, PlantState& out) = 0;
  /// Loop thread, each cycle after the step; `dt` is the loop period.
  virtual void write(double time, double dt, const ActuatorCommand& command) = 0;
};

}  // namespace ctrkit::control
