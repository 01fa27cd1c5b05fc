#include "ctrkit/control/pid.hpp"

#include <algorithm>

namespace ctrkit::control {

void JointPid::configure(double kp, double ki, double kd, double limit) {
  kp_ = kp;
  ki_ = ki;
  kd_ = kd;
  limit_ = limit;
  integral_ = 0.0;
}

double JointPid::update(double error, double velocity, double dt) noexcept {
  const double unsat = kp_ * error + ki_ * integral_ - kd_ * velocity;
  const double out = std::min(std::max(unsat, -limit_), limit_);
  if (out == unsat || (unsat > out) != (error > 0)) integral_ += error * dt;
  return out;
}

}  // namespace ctrkit::control
