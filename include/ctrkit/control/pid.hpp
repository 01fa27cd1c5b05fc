// One joint's PID controller: derivative on the measured velocity (no kick when
// the target jumps), output saturation and integral anti-windup.
#pragma once

namespace ctrkit::control {

class JointPid {
 public:
  void configure(double kp, double ki, double kd, double limit);
  /// Output for one step of `dt` s; the integral only grows while the output is
  /// not saturated or while the error unwinds it.
  double update(double error, double velocity, double dt) noexcept;
  void reset() noexcept { integral_ = 0.0; }
  double integral() const noexcept { return integral_; }

 private:
  double kp_ = 0, ki_ = 0, kd_ = 0, limit_ = 0, integral_ = 0;
};

}  // namespace ctrkit::control
