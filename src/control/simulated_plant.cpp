#include "ctrkit/control/simulated_plant.hpp"
#include "ctrkit/input_error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include "../number_text.hpp"

namespace ctrkit::control {

void validate(const PlantSettings& s) {
  for (int group = 0; group < 2; ++group) {
    const ActuatorSettings& a = group == 0 ? s.rotation : s.translation;
    const char* g = group == 0 ? "rotation" : "translation";
    const std::pair<const char*, double> fields[] = {
        {"max_velocity", a.max_velocity}, {"max_acceleration", a.max_acceleration}, {"viscous", a.viscous},
        {"coulomb", a.coulomb}, {"encoder_resolution", a.encoder_resolution}, {"kp", a.kp}, {"ki", a.ki},
        {"kd", a.kd}};
    for (const auto& [name, v] : fields) {
      const bool limit = std::string(name) == "max_velocity" || std::string(name) == "max_acceleration";
      if (!std::isfinite(v) || v < 0 || (limit && v == 0))
        throw InputError(std::string("plant: ") + g + "." + name + " must be a finite number >= 0" +
                                    (limit ? " (> 0 for limits)" : "") + ", got " + detail::format_g(v, 10));
    }
    // What the loop can sample: at its 1 kHz (period h = 1 ms) the PID and the explicit
    // integration of the stage stay stable only for kp h^2, kd h, ki h^3, viscous h <= 1
    // (1e300 saturated every command and ran with no flag, the beads 16 mm off).
    const struct {
      const char* name;
      double value, most;
      const char* unit;
    } sampled[] = {{"kp", a.kp, 1e6, "1/s^2"}, {"ki", a.ki, 1e9, "1/s^3"}, {"kd", a.kd, 1e3, "1/s"},
                   {"viscous", a.viscous, 1e3, "1/s"}};
    for (const auto& f : sampled)
      if (f.value > f.most)
        throw InputError(std::string("plant: ") + g + "." + f.name + " must be at most " + detail::format_g(f.most) +
                         " " + f.unit + " (the loop samples it at 1 kHz), got " + detail::format_g(f.value, 10));
    // Below this a position / resolution ratio overflows for any joint value.
    if (a.encoder_resolution > 0 && a.encoder_resolution < 1e-12)
      throw InputError(std::string("plant: ") + g + ".encoder_resolution must be 0 or >= 1e-12, got " +
                                  detail::format_g(a.encoder_resolution, 10));
  }
  validate(s.load);
}

SimulatedJoints::SimulatedJoints(const Robot& robot, PlantSettings settings)
    : n_(robot.num_joints()), num_tubes_(robot.num_tubes()), settings_(settings),
      coupled_(robot.coupled_constraints()) {
  validate(settings_);
  for (int j = 0; j < n_; ++j) {
    if (j < num_tubes_) {
      lo_[j] = robot.description().rotations[static_cast<size_t>(j)].lower;
      hi_[j] = robot.description().rotations[static_cast<size_t>(j)].upper;
    } else {
      lo_[j] = robot.description().translations[static_cast<size_t>(j - num_tubes_)].lower;
      hi_[j] = robot.description().translations[static_cast<size_t>(j - num_tubes_)].upper;
    }
  }
}

void SimulatedJoints::reset(const double* q) {
  for (int j = 0; j < n_; ++j) {
    x_[j] = std::min(std::max(q[j], lo_[j]), hi_[j]);
    v_[j] = 0.0;
  }
}

void SimulatedJoints::step(const double* accel, double dt) noexcept {
  for (int j = 0; j < n_; ++j) {
    const ActuatorSettings& a = j < num_tubes_ ? settings_.rotation : settings_.translation;
    double acc = std::isfinite(accel[j]) ? std::min(std::max(accel[j], -a.max_acceleration), a.max_acceleration) : 0.0;
    acc -= a.viscous * v_[j];
    if (std::fabs(v_[j]) > 1e-9) acc -= a.coulomb * (v_[j] > 0 ? 1.0 : -1.0);
    v_[j] = std::min(std::max(v_[j] + acc * dt, -a.max_velocity), a.max_velocity);
    x_[j] += v_[j] * dt;
    if (x_[j] < lo_[j] || x_[j] > hi_[j]) {  // hard stop
      x_[j] = std::min(std::max(x_[j], lo_[j]), hi_[j]);
      v_[j] = 0.0;
    }
  }
  // Carriages meeting: back onto the limit along its normal, the closing velocity
  // stopped (a plastic contact).
  for (const CoupledConstraint& c : coupled_) {
    const double gap = c.value(x_) - c.bound;
    if (gap >= 0.0) continue;
    double norm2 = 0.0, closing = 0.0;
    for (int k = 0; k < c.count; ++k) {
      norm2 += c.coef[k] * c.coef[k];
      closing += c.coef[k] * v_[c.joint[k]];
    }
    if (norm2 <= 0.0) continue;
    for (int k = 0; k < c.count; ++k) {
      const int j = c.joint[k];
      x_[j] = std::min(std::max(x_[j] - gap / norm2 * c.coef[k], lo_[j]), hi_[j]);
      if (closing < 0.0) v_[j] -= closing / norm2 * c.coef[k];
    }
  }
}

void SimulatedJoints::measured(double* q) const noexcept {
  for (int j = 0; j < n_; ++j) {
    const double r = (j < num_tubes_ ? settings_.rotation : settings_.translation).encoder_resolution;
    q[j] = r > 0 ? std::round(x_[j] / r) * r : x_[j];
  }
}

void SimulatedPlant::prepare(const double* q0, double, double* q_now) {
  joints_.reset(q0);
  joints_.measured(q_now);
  time_ = std::numeric_limits<double>::quiet_NaN();
  for (double& a : acceleration_) a = 0.0;
}

void SimulatedPlant::advance(const double* acceleration, double duration) noexcept {
  if (!(duration > 0.0)) return;
  // Bounded work whatever the gap (a clock far ahead runs coarser steps, not forever).
  const double steps = std::min(std::ceil(duration / kMaxSimulatedStep - 1e-9), 1e5);
  const int count = static_cast<int>(std::max(1.0, steps));
  for (int k = 0; k < count; ++k) joints_.step(acceleration, duration / count);
}

void SimulatedPlant::read(double time, PlantState& out) {
  // Catch up with loop time after skipped cycles (gaps under a microsecond are rounding).
  if (std::isfinite(time_) && time > time_ + 1e-6) advance(acceleration_, time - time_);
  if (std::isfinite(time)) time_ = std::isfinite(time_) ? std::max(time_, time) : time;
  joints_.measured(out.q);
  for (int j = 0; j < joints_.num_joints(); ++j) out.v[j] = joints_.velocity()[j];
  out.valid = true;
  out.age_s = 0.0;
  out.sample_time_s = time;
  out.fresh = true;
}

void SimulatedPlant::write(double time, double dt, const ActuatorCommand& command) {
  for (int j = 0; j < joints_.num_joints(); ++j) acceleration_[j] = command.acceleration[j];
  advance(acceleration_, dt);
  if (std::isfinite(time) && std::isfinite(dt)) time_ = std::max(std::isfinite(time_) ? time_ : time, time + dt);
}

}  // namespace ctrkit::control
