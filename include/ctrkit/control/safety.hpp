// The loop's safety checks as pure functions (no state, no clock): what a
// command must satisfy to be followed, how a jump is approached, and the
// saturated force feedback that stays finite for any finite input.
#pragma once

#include <cstdint>

#include "ctrkit/lie_group.hpp"

namespace ctrkit::control {

/// A command the loop may follow: finite, tangent of length > 1e-9, position
/// within `max_distance` (m) of the base.
bool plausible_command(const double* position, const double* tangent, double max_distance) noexcept;

/// Moves (want, want_tangent) toward the request by at most `max_step` (m) and
/// `max_angle` (rad) from (current, current_tangent); returns kSafetyRateLimited
/// when it had to. Tangents are unit vectors.
std::uint32_t rate_limit(const Vec3& current, const Vec3& current_tangent, double max_step, double max_angle,
                         Vec3& want, Vec3& want_tangent) noexcept;

/// gain * (slave - master), saturated at `limit` (N) along the same direction.
/// Finite for every finite input (a master at 1e307 m gets `limit` newtons, not
/// NaN); false, and zero force, when an input is not finite.
bool feedback_force(const Vec3& slave, const Vec3& master, double gain, double limit, Vec3& force) noexcept;

/// The virtual fixture's force on the master (LoopSettings::anatomy, loop_settings.hpp):
/// stiffness * w * max(0, (slave - master) . n) n with w = clamp(1 - (c - clearance) /
/// range, 0, 1), c the commanded backbone's clearance at its closest point and n the
/// wall's unit normal there (toward free space), saturated at `limit` (N). Zero from
/// `range` above the margin and for a master on the free side of the slave; false,
/// and zero, when an input is not finite.
bool wall_force(const Vec3& slave, const Vec3& master, const Vec3& normal, double c, double clearance, double range,
                double stiffness, double limit, Vec3& force) noexcept;

}  // namespace ctrkit::control
