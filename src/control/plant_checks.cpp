#include "ctrkit/control/plant_checks.hpp"

#include <algorithm>
#include <cmath>

#include "ctrkit/control/safety_flags.hpp"

namespace ctrkit::control {

PlantChecks::PlantChecks(const Robot& robot, const LoopSettings& settings, const PlantSettings& plant_settings)
    : robot_(robot), settings_(settings.plant_checks), n_(robot.num_joints()), num_tubes_(robot.num_tubes()) {
  const double period = 1.0 / settings.rate_hz;
  const RobotDescription& d = robot.description();
  for (int j = 0; j < n_; ++j) {
    const bool rotation = j < num_tubes_;
    const double tol = rotation ? settings_.rotation_tolerance : settings_.translation_tolerance;
    tolerance_[j] = tol;
    if (rotation) {
      lo_[j] = d.rotations[static_cast<size_t>(j)].lower - tol;
      hi_[j] = d.rotations[static_cast<size_t>(j)].upper + tol;
    } else {
      lo_[j] = d.translations[static_cast<size_t>(j - num_tubes_)].lower - tol;
      hi_[j] = d.translations[static_cast<size_t>(j - num_tubes_)].upper + tol;
    }
    const ActuatorSettings& a = plant_settings.joint(robot, j);
    v_max_[j] = a.max_velocity;
    // The velocity check's allowance beside the relative one: two encoder counts
    // (the positions are quantized) and two cycles at full speed (the velocities
    // are sampled, the positions integrated between samples).
    slack_[j] = 2.0 * a.encoder_resolution + 2.0 * period * a.max_velocity;
    error_bound_[j] = rotation ? settings_.rotation_following_error : settings_.translation_following_error;
    move_[j] = std::max(2.0 * a.encoder_resolution, 1e-9);
  }
}

void PlantChecks::reset() {
  latched_ = 0;
  tripped_joint_ = -1;
  tripped_value_ = 0.0;
  window_open_ = false;
  slot_count_ = current_ = 0;
}

void PlantChecks::open_slot(double time, const double* commanded, const PlantState& m) noexcept {
  current_ = slot_count_ == 0 ? 0 : (current_ + 1) % kSlots;
  slot_count_ = std::min(slot_count_ + 1, kSlots);
  Slot& s = slots_[current_];
  s.t0 = time;
  for (int j = 0; j < n_; ++j) {
    s.cmd_lo[j] = s.cmd_hi[j] = commanded[j];
    s.meas_lo[j] = s.meas_hi[j] = m.q[j];
    s.error_min[j] = std::fabs(commanded[j] - m.q[j]);
    s.speed_max[j] = std::fabs(m.v[j]);
  }
}

void PlantChecks::trip(std::uint32_t flag, int joint, double value) noexcept {
  if (latched_before_ != 0) return;
  if (latched_ == 0) {
    tripped_joint_ = joint;
    tripped_value_ = value;
  }
  latched_ |= flag;
}

std::uint32_t PlantChecks::check(double time, const PlantState& m, const double* q_commanded) noexcept {
  latched_before_ = latched_;
  // Range: the joint limits, then the coupled limits, each with its tolerance.
  for (int j = 0; j < n_; ++j)
    if (!(m.q[j] >= lo_[j] && m.q[j] <= hi_[j])) trip(kSafetyJointRange, j, m.q[j]);
  const auto& coupled = robot_.coupled_constraints();
  for (std::size_t k = 0; k < coupled.size(); ++k)
    if (coupled[k].value(m.q) < coupled[k].bound - settings_.translation_tolerance)
      trip(kSafetyJointRange, -1 - static_cast<int>(k), coupled[k].value(m.q));

  // Velocity: bounded at once; consistent with the positions over a window.
  for (int j = 0; j < n_; ++j)
    if (!(std::fabs(m.v[j]) <= settings_.velocity_margin * v_max_[j])) trip(kSafetyVelocity, j, m.v[j]);
  if (m.fresh && std::isfinite(m.sample_time_s)) {
    if (!window_open_ || m.sample_time_s < prev_t_) {  // a clock that went back restarts the window
      window_open_ = true;
      w_t0_ = prev_t_ = m.sample_time_s;
      for (int j = 0; j < n_; ++j) {
        w_q0_[j] = m.q[j];
        w_int_[j] = 0.0;
        prev_v_[j] = m.v[j];
      }
    } else {
      const double dt = m.sample_time_s - prev_t_;
      for (int j = 0; j < n_; ++j) {
        w_int_[j] += 0.5 * (prev_v_[j] + m.v[j]) * dt;
        prev_v_[j] = m.v[j];
      }
      prev_t_ = m.sample_time_s;
      if (prev_t_ - w_t0_ >= settings_.velocity_window_s) {
        for (int j = 0; j < n_; ++j) {
          const double moved = m.q[j] - w_q0_[j];
          const double allowed =
              settings_.velocity_agreement * std::max(std::fabs(moved), std::fabs(w_int_[j])) + slack_[j];
          if (!(std::fabs(moved - w_int_[j]) <= allowed)) trip(kSafetyVelocity, j, m.v[j]);
        }
        window_open_ = false;  // the next sample starts the next window
      }
    }
  }

  // Following: the ranges of the last window, slot by slot.
  const double slot_length = settings_.following_window_s / (kSlots - 1);
  if (slot_count_ == 0 || time - slots_[current_].t0 >= slot_length * (1.0 - 1e-9) || time < slots_[current_].t0) {
    if (slot_count_ > 0 && time < slots_[current_].t0) slot_count_ = 0;  // the clock went back: start over
    open_slot(time, q_commanded, m);
  }
  Slot& now = slots_[current_];
  for (int j = 0; j < n_; ++j) {
    now.cmd_lo[j] = std::min(now.cmd_lo[j], q_commanded[j]);
    now.cmd_hi[j] = std::max(now.cmd_hi[j], q_commanded[j]);
    now.meas_lo[j] = std::min(now.meas_lo[j], m.q[j]);
    now.meas_hi[j] = std::max(now.meas_hi[j], m.q[j]);
    now.error_min[j] = std::min(now.error_min[j], std::fabs(q_commanded[j] - m.q[j]));
    now.speed_max[j] = std::max(now.speed_max[j], std::fabs(m.v[j]));
  }
  if (slot_count_ == kSlots) {  // the slots span at least a window
    for (int j = 0; j < n_; ++j) {
      double cmd_lo = now.cmd_lo[j], cmd_hi = now.cmd_hi[j], meas_lo = now.meas_lo[j], meas_hi = now.meas_hi[j];
      double error = now.error_min[j], speed = now.speed_max[j];
      for (const Slot& sl : slots_) {
        cmd_lo = std::min(cmd_lo, sl.cmd_lo[j]);
        cmd_hi = std::max(cmd_hi, sl.cmd_hi[j]);
        meas_lo = std::min(meas_lo, sl.meas_lo[j]);
        meas_hi = std::max(meas_hi, sl.meas_hi[j]);
        error = std::min(error, sl.error_min[j]);
        speed = std::max(speed, sl.speed_max[j]);
      }
      // Still: moved less than two counts, and never reported the speed that would
      // cover them in the window (a joint turning around passes through zero speed
      // but reports more on either side).
      const bool still = meas_hi - meas_lo < move_[j] && speed < move_[j] / settings_.following_window_s;
      // Commanded away: the command moved by ten counts and by the bound itself (a
      // servo in stiction, its integrator winding up, is still for a while with an
      // error beyond the bound, but its command is then nearly still too).
      const bool commanded_away =
          cmd_hi - cmd_lo >= std::max(10.0 * move_[j], error_bound_[j]) && error > error_bound_[j];
      // At a stop (within two counts of a joint limit) the stop holds the joint.
      const bool at_stop = m.q[j] <= lo_[j] + tolerance_[j] + move_[j] || m.q[j] >= hi_[j] - tolerance_[j] - move_[j];
      if (still && !at_stop && (commanded_away || error > 20.0 * error_bound_[j]))
        trip(kSafetyFollowingError, j, q_commanded[j] - m.q[j]);
    }
  }
  return latched_;
}

}  // namespace ctrkit::control
