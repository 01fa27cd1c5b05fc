// The loop's settings: what a cycle follows, how fast, and within which limits.
// One struct for the cycle, the real-time loop and any planner that simulates
// the loop (command_follower.hpp), so that they cannot disagree.
#pragma once

#include <memory>

#include "ctrkit/anatomy.hpp"

namespace ctrkit::control {

/// The anatomy the robot works in (a scene's meshes, docs/clearance.md): every
/// cycle the measured joints' clearance (kSafetyClearance below `clearance`), the
/// IK keeping the commanded joints `clearance + command_margin` clear, and the
/// virtual fixture: where the target lies beyond the anatomy the IK's answer slides
/// along the wall (kSafetyFixture) and the wall pushes the master back,
///
///   F_wall = fixture_stiffness * w * max(0, (slave - master) . n) n,
///   w = clamp(1 - (c - clearance) / fixture_range, 0, 1),
///
/// n the wall's normal at the commanded backbone's closest point (toward free
/// space), c its clearance: zero from fixture_range above the margin, added to the
/// feedback and saturated with it at force_limit.
struct AnatomySettings {
  /// The meshes, their distance grid built (Anatomy::build_field); nullptr: no anatomy.
  std::shared_ptr<const Anatomy> anatomy;
  double clearance = 0.0;          ///< m: the scene's
  double command_margin = 2.5e-4;  ///< m: the commanded joints kept this much clearer (the measured ones lag)
  double sample_spacing = 2e-3;    ///< m along the backbone (docs/performance.md: the cost per cycle)
  double fixture_range = 1e-3;     ///< m above the margin over which the wall's force fades out
  double fixture_stiffness = 500.0;  ///< N/m
};

/// Per-cycle limits of an IK call: at most `max_evaluations` evaluations (the
/// model IK: model evaluations, one an iteration; the exact IK: exact FK solves
/// and analytic Jacobian passes) and `max_microseconds` (0: no time limit).
struct IKBudget {
  int max_evaluations = 8;
  double max_microseconds = 300.0;
};

/// Bounds of the checks on every measurement (plant_checks.hpp).
struct PlantCheckSettings {
  double rotation_tolerance = 0.02;       ///< rad beyond a rotation limit
  double translation_tolerance = 0.5e-3;  ///< m beyond a translation or coupled limit
  double velocity_margin = 1.5;           ///< times the actuator's max_velocity
  /// Window over which the integral of the measured velocities must agree with
  /// the change of the measured positions, s (on the plant's clock), and the
  /// disagreement allowed: this fraction of the larger of the two, plus two
  /// encoder counts and two cycles at the actuator's maximum velocity.
  double velocity_window_s = 0.02;
  double velocity_agreement = 0.5;
  /// A joint that does not follow its commands (a stuck driver): over the last
  /// following_window_s its measured position stayed within two encoder counts
  /// and its measured speed below two counts a window, while its following
  /// error stayed above the bound (rad, m) all along and its command moved by
  /// at least the bound and ten counts (or the error is twenty times the bound).
  /// An honest servo does not trip it: it is still only for a moment at its
  /// turn-arounds (reporting speed on either side), moves well within the
  /// window after a command jumps away, and when it sticks (stiction, its
  /// integrator winding up) its command is nearly still.
  double rotation_following_error = 0.005;
  double translation_following_error = 1e-4;
  double following_window_s = 0.03;
};

struct LoopSettings {
  double rate_hz = 1000.0;
  double watchdog_s = 0.05;
  double max_tip_speed = 0.2;         ///< m/s: commands jumping faster are approached at this speed
  double max_tangent_rate = 3.0;      ///< rad/s
  double workspace_tolerance = 2e-3;  ///< m: IK error above this counts as out of the workspace
  double max_command_distance = 1.0;  ///< m from the base: farther commands are refused as implausible
  double force_gain = 200.0;          ///< N/m: force feedback = gain * (slave - master), saturated
  double force_limit = 3.0;           ///< N
  IKBudget ik_budget;                 ///< the IK's, each cycle
  int fk_max_iterations = 30;         ///< Newton steps of the slave tip (exact model)
  PlantCheckSettings plant_checks;    ///< what a measurement must satisfy to be believed
  bool request_realtime = true;       ///< ask for SCHED_FIFO and locked memory
  AnatomySettings anatomy;            ///< none by default
};

/// Throws std::invalid_argument naming the field.
void validate(const LoopSettings& settings);

}  // namespace ctrkit::control
