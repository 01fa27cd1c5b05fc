#include "ctrkit/control/loop_settings.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "../number_text.hpp"

namespace ctrkit::control {

void validate(const LoopSettings& s) {
  auto positive = [](const char* name, double v) {
    if (!std::isfinite(v) || !(v > 0))
      throw std::invalid_argument(std::string("loop settings: ") + name + " must be finite and > 0, got " +
                                  detail::format_g(v, 10));
  };
  if (!(s.rate_hz >= 10.0 && s.rate_hz <= 20000.0))
    throw std::invalid_argument("loop settings: loop rate must be in [10, 20000] Hz, got " + detail::format_g(s.rate_hz, 10));
  positive("watchdog_s", s.watchdog_s);
  positive("max_tip_speed", s.max_tip_speed);
  positive("max_tangent_rate", s.max_tangent_rate);
  positive("workspace_tolerance", s.workspace_tolerance);
  positive("max_command_distance", s.max_command_distance);
  positive("force_limit", s.force_limit);
  if (!std::isfinite(s.force_gain) || s.force_gain < 0)
    throw std::invalid_argument("loop settings: force_gain must be finite and >= 0, got " + detail::format_g(s.force_gain, 10));
  if (!std::isfinite(s.ik_budget.max_microseconds) || s.ik_budget.max_microseconds < 0)
    throw std::invalid_argument("loop settings: ik_budget.max_microseconds must be finite and >= 0, got " +
                                detail::format_g(s.ik_budget.max_microseconds, 10));
  if (s.ik_budget.max_evaluations < 1 || s.ik_budget.max_evaluations > 1000)
    throw std::invalid_argument("loop settings: ik_budget.max_evaluations must be in [1, 1000], got " +
                                std::to_string(s.ik_budget.max_evaluations));
  const PlantCheckSettings& c = s.plant_checks;
  positive("plant_checks.rotation_tolerance", c.rotation_tolerance);
  positive("plant_checks.translation_tolerance", c.translation_tolerance);
  positive("plant_checks.velocity_window_s", c.velocity_window_s);
  positive("plant_checks.velocity_agreement", c.velocity_agreement);
  positive("plant_checks.rotation_following_error", c.rotation_following_error);
  positive("plant_checks.translation_following_error", c.translation_following_error);
  positive("plant_checks.following_window_s", c.following_window_s);
  // Below 1 an honest actuator at its maximum velocity would be called a liar.
  if (!std::isfinite(c.velocity_margin) || !(c.velocity_margin >= 1.0))
    throw std::invalid_argument("loop settings: plant_checks.velocity_margin must be finite and >= 1, got " +
                                detail::format_g(c.velocity_margin, 10));
  if (s.fk_max_iterations < 1 || s.fk_max_iterations > 1000)
    throw std::invalid_argument("loop settings: fk_max_iterations must be in [1, 1000], got " +
                                std::to_string(s.fk_max_iterations));
}

}  // namespace ctrkit::control
