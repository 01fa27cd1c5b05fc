#include "ctrkit/control/loop_settings.hpp"
#include "ctrkit/input_error.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "../number_text.hpp"

namespace ctrkit::control {

void validate(const LoopSettings& s) {
  auto positive = [](const char* name, double v) {
    if (!std::isfinite(v) || !(v > 0))
      throw InputError(std::string("loop settings: ") + name + " must be finite and > 0, got " +
                                  detail::format_g(v, 10));
  };
  if (!(s.rate_hz >= 10.0 && s.rate_hz <= 20000.0))
    throw InputError("loop settings: loop rate must be in [10, 20000] Hz, got " + detail::format_g(s.rate_hz, 10));
  positive("watchdog_s", s.watchdog_s);
  positive("max_tip_speed", s.max_tip_speed);
  positive("max_tangent_rate", s.max_tangent_rate);
  positive("workspace_tolerance", s.workspace_tolerance);
  positive("max_command_distance", s.max_command_distance);
  positive("force_limit", s.force_limit);
  if (!std::isfinite(s.force_gain) || s.force_gain < 0)
    throw InputError("loop settings: force_gain must be finite and >= 0, got " + detail::format_g(s.force_gain, 10));
  if (!std::isfinite(s.ik_budget.max_microseconds) || s.ik_budget.max_microseconds < 0)
    throw InputError("loop settings: ik_budget.max_microseconds must be finite and >= 0, got " +
                                detail::format_g(s.ik_budget.max_microseconds, 10));
  if (s.ik_budget.max_evaluations < 1 || s.ik_budget.max_evaluations > 1000)
    throw InputError("loop settings: ik_budget.max_evaluations must be in [1, 1000], got " +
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
    throw InputError("loop settings: plant_checks.velocity_margin must be finite and >= 1, got " +
                                detail::format_g(c.velocity_margin, 10));
  const AnatomySettings& a = s.anatomy;
  if (a.anatomy != nullptr) {
    if (!a.anatomy->field_info().built)
      throw InputError("loop settings: anatomy: its distance grid is not built (Anatomy::build_field)");
    if (!(a.clearance >= 0.0 && a.clearance + a.command_margin <= 0.05))
      throw InputError("loop settings: anatomy.clearance must be in [0, 0.05] m with its command margin, got " +
                                  detail::format_g(a.clearance, 10));
    if (!(a.command_margin >= 0.0 && a.command_margin <= 0.01))
      throw InputError("loop settings: anatomy.command_margin must be in [0, 0.01] m, got " +
                                  detail::format_g(a.command_margin, 10));
    if (!(a.sample_spacing >= 1e-4 && a.sample_spacing <= 4e-3))
      throw InputError("loop settings: anatomy.sample_spacing must be in [0.1, 4] mm, got " +
                                  detail::format_g(a.sample_spacing * 1e3, 10) + " mm");
    positive("anatomy.fixture_range", a.fixture_range);
    if (!std::isfinite(a.fixture_stiffness) || a.fixture_stiffness < 0)
      throw InputError("loop settings: anatomy.fixture_stiffness must be finite and >= 0, got " +
                                  detail::format_g(a.fixture_stiffness, 10));
  }
  if (s.fk_max_iterations < 1 || s.fk_max_iterations > 1000)
    throw InputError("loop settings: fk_max_iterations must be in [1, 1000], got " +
                                std::to_string(s.fk_max_iterations));
}

}  // namespace ctrkit::control
