// The loop's safety flags: the one definition. Telemetry records, feedback
// packets (docs/teleop-protocol.md), the actuator protocol's hold bit, the
// Python package and the viewer all take the bits and names from here (the
// binding exports kSafetyFlags as ctrkit._core.SAFETY_FLAGS).
#pragma once

#include <cstddef>
#include <cstdint>

namespace ctrkit::control {

/// Why a cycle did not follow the master command as given. Every flag except
/// kSafetyRateLimited means the robot is held (the desired joints do not move).
enum SafetyFlag : std::uint32_t {
  kSafetyOk = 0,
  kSafetyWatchdog = 1u << 0,         ///< no fresh command within the watchdog time
  kSafetyBadCommand = 1u << 1,       ///< NaN, infinite, zero-tangent or implausibly far command refused
  kSafetyRateLimited = 1u << 2,      ///< the command jumped: approached at bounded speed (not a hold)
  kSafetyWorkspace = 1u << 3,        ///< out of the workspace: the last reachable target is held
  kSafetyStopped = 1u << 4,          ///< no command yet
  kSafetyIkFailed = 1u << 5,         ///< the IK gave no usable joints (invalid, non-finite or threw)
  kSafetyFkNotConverged = 1u << 6,   ///< the exact tip of the measured joints did not converge
  kSafetyPlantLost = 1u << 7,        ///< no valid measurement from the plant in time, or a driver fault
  kSafetyNotFinite = 1u << 8,        ///< a non-finite value inside the loop (measurement, tip, force)
  kSafetyException = 1u << 9,        ///< an exception in the loop thread: the loop stopped
  kSafetyMailboxBusy = 1u << 10,     ///< the command mailbox stayed busy for the bounded retries
  kSafetyLoadNotConverged = 1u << 11,  ///< the tip under the plant's load (force, contact) did not converge
  /// The exact model of the measured joints is on an unstable branch (stability
  /// measure <= 0, FKResult::stability): the robot is about to snap.
  kSafetyUnstable = 1u << 12,
  /// The IK's answer lies outside the fitted model's domain (CycleIK::in_domain):
  /// the model only extrapolates there, so its answer is not commanded.
  kSafetyOutOfDomain = 1u << 13,
  /// The plant reports joints outside the robot's limits (or coupled limits) by
  /// more than LoopSettings::joint_range_tolerance: a lying or miscalibrated
  /// driver. Latched until the next start.
  kSafetyJointRange = 1u << 14,
  /// The plant reports a velocity beyond the actuator's (PlantSettings) by the
  /// margin, or one the change of the measured position contradicts. Latched.
  kSafetyVelocity = 1u << 15,
  /// The measured joints stayed farther from the commanded ones than the
  /// following-error bound for longer than its window: a driver that does not
  /// move as commanded (stuck, disconnected motor). Latched.
  kSafetyFollowingError = 1u << 16,
  /// The measured joints' backbone is closer to the anatomy than its clearance
  /// (LoopSettings::anatomy): hold, as the other flags do.
  kSafetyClearance = 1u << 17,
  /// The target lies beyond the anatomy: the IK's answer keeps the clearance and
  /// the tip slides along the wall or stops there (a virtual fixture). Not a hold:
  /// the answer is commanded, and the wall's force is fed back.
  kSafetyFixture = 1u << 18,
};

struct SafetyFlagInfo {
  std::uint32_t bit;
  const char* name;     ///< identifier (Python, CSV, JSON)
  const char* meaning;  ///< for people (viewer, docs)
};

inline constexpr SafetyFlagInfo kSafetyFlags[] = {
    {kSafetyWatchdog, "watchdog", "no fresh command: holding"},
    {kSafetyBadCommand, "bad_command", "command refused (not finite or implausible): holding"},
    {kSafetyRateLimited, "rate_limited", "command jumped: approached at bounded speed"},
    {kSafetyWorkspace, "workspace", "out of the workspace: holding the last reachable target"},
    {kSafetyStopped, "stopped", "no command yet: holding"},
    {kSafetyIkFailed, "ik_failed", "inverse kinematics failed: holding"},
    {kSafetyFkNotConverged, "fk_not_converged", "tip of the measured joints not converged: holding"},
    {kSafetyPlantLost, "plant_lost", "plant lost or faulted: holding"},
    {kSafetyNotFinite, "not_finite", "non-finite value in the loop: holding"},
    {kSafetyException, "exception", "exception in the loop: stopped"},
    {kSafetyMailboxBusy, "mailbox_busy", "command mailbox busy: no fresh command this cycle"},
    {kSafetyLoadNotConverged, "load_not_converged", "tip under the modelled load (contact) not converged: holding"},
    {kSafetyUnstable, "unstable", "measured joints on an unstable branch of the exact model (snap): holding"},
    {kSafetyOutOfDomain, "out_of_domain",
     "target needs joints outside the fitted model's domain: holding (the exact IK works there)"},
    {kSafetyJointRange, "joint_range", "plant reports joints outside the robot's limits: holding until restarted"},
    {kSafetyVelocity, "velocity",
     "plant reports velocities beyond the actuators' or contradicting its positions: holding until restarted"},
    {kSafetyFollowingError, "following_error",
     "measured joints do not follow the commanded ones: holding until restarted"},
    {kSafetyClearance, "clearance", "measured joints closer to the anatomy than its clearance: holding"},
    {kSafetyFixture, "fixture", "target beyond the anatomy: the tip slides along it (virtual fixture)"},
};
inline constexpr std::size_t kNumSafetyFlags = sizeof(kSafetyFlags) / sizeof(kSafetyFlags[0]);

/// Cycles without a live master command (not recorded as master input, not
/// counted in tracking errors).
inline constexpr std::uint32_t kSafetyNoCommand =
    kSafetyWatchdog | kSafetyBadCommand | kSafetyStopped | kSafetyMailboxBusy;
/// The plant's measurement is not believed: the driver's checks (latched until
/// the next start, as a lost plant is).
inline constexpr std::uint32_t kSafetyPlantFaults =
    kSafetyPlantLost | kSafetyJointRange | kSafetyVelocity | kSafetyFollowingError;
/// Faults: something inside the loop or the plant failed (not the master's doing).
inline constexpr std::uint32_t kSafetyFaults = kSafetyIkFailed | kSafetyFkNotConverged | kSafetyNotFinite |
                                               kSafetyException | kSafetyLoadNotConverged | kSafetyUnstable |
                                               kSafetyPlantFaults;
/// What the IK stage raises when it holds (command_follower.hpp): its answer is
/// not commanded.
inline constexpr std::uint32_t kSafetyFollowerHolds = kSafetyIkFailed | kSafetyWorkspace | kSafetyOutOfDomain;
/// Every flag that holds the robot (the desired joints stay, the actuator
/// command's hold bit, zero force feedback): all but rate_limited and fixture.
inline constexpr std::uint32_t kSafetyHolds = ~(kSafetyRateLimited | kSafetyFixture);

}  // namespace ctrkit::control
