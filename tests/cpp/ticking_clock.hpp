// A fake IK clock for the time-budget tests: every reading advances it by `step`
// microseconds, so a budget is spent after a known number of readings.
#pragma once

#include "ctrkit/inverse_kinematics.hpp"

namespace ctrkit::testing {

struct TickingClock final : IKClock {
  double t = 0.0, step = 0.0;
  explicit TickingClock(double step_us = 0.0) : step(step_us) {}
  double now_us() override {
    const double now = t;
    t += step;
    return now;
  }
};

}  // namespace ctrkit::testing
