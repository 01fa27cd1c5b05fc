// A load on the simulated robot's tip (plant files, docs/plant-format.md): a
// constant force, and/or a stiff frictionless contact plane that pushes the tip
// back along its normal while the tip is behind it,
//
//   F_tip = F_const + k max(0, (p0 - p_tip) . n) n,
//
// with p_tip the tip of the exact model *under that force* (docs/loads.md): the
// contact force is a fixed point, found by safeguarded Newton on its magnitude
// with the compliance n^T (dp/dF) n of the loaded solver. The loop's exact model
// of the measured joints uses it (cycle.hpp), so a load-free IK meets a robot
// that deflects; the force feedback may reflect F_tip (ForceFeedback).
#pragma once

#include <string>

#include <limits>

#include <memory>

#include "ctrkit/loaded_kinematics.hpp"

namespace ctrkit::control {

/// What the loop sends to the master as force feedback.
enum class ForceFeedback {
  kPositionError = 0,  ///< the paper's law: gain * (slave - master), saturated
  kTipLoad = 1,        ///< the modelled force on the tip (constant + contact) * feedback_scale, saturated
  kBoth = 2,           ///< the two, each saturated, summed and saturated
};

/// The plant file's `load:` section. Zero force and no contact: no load (the
/// loop solves the unloaded model, as without this section).
struct TipLoadSettings {
  Vec3 force = Vec3::Zero();  ///< constant force on the tip, N, base frame
  bool contact = false;       ///< a contact plane is present
  Vec3 plane_point = Vec3::Zero();    ///< a point of the plane, m, base frame
  Vec3 plane_normal = Vec3::UnitZ();  ///< unit normal, pointing out of the surface (toward free space)
  double stiffness = 0.0;             ///< N/m, > 0 with a contact
  /// N m^2 per unit of relative stiffness: required for a robot whose file gives
  /// relative_EI (the loaded model needs stiffness in N m^2), refused otherwise.
  double stiffness_unit = 0.0;
  ForceFeedback feedback = ForceFeedback::kPositionError;
  double feedback_scale = 1.0;  ///< master force per tip force (kTipLoad, kBoth)
  bool active() const { return contact || !force.isZero(0.0); }
};

/// Throws std::invalid_argument naming the field (`load.contact.stiffness`, ...)
/// for a non-finite value, a contact stiffness <= 0 or a normal that is not a unit
/// vector (within 1e-9; the file reader normalises), a negative stiffness_unit or
/// feedback_scale.
void validate(const TipLoadSettings& settings);

/// The robot the loaded model solves for `robot` under these settings: a copy
/// with every stiffness times stiffness_unit when the robot has relative
/// stiffness. Throws std::invalid_argument saying why when a relative-stiffness
/// robot gets no stiffness_unit, or an absolute one gets one.
RobotDescription loaded_description(const Robot& robot, const TipLoadSettings& settings);

/// The tip of the robot's joints under the load, solved each call from the last
/// call's solution. Allocates nothing after construction.
class TipLoadModel {
 public:
  struct Result {
    bool converged = false;    ///< the loaded solver and the contact iteration both converged
    bool loaded_converged = false;  ///< the loaded solver converged (else the contact iteration did not)
    Vec3 force = Vec3::Zero();  ///< total force on the tip, N, base frame
    double contact_force = 0.0; ///< along the normal, N (>= 0)
    double penetration = 0.0;   ///< (p0 - p_tip) . n, m (< 0: clear of the plane)
    int solves = 0;             ///< loaded solves this call
    /// The loaded equilibrium's stability measure (LoadedDerivatives::stability,
    /// docs/loads.md): > 0 stable, <= 0 past a conjugate point (the robot snaps
    /// under this load). NaN when not converged.
    double stability = std::numeric_limits<double>::quiet_NaN();
    const LoadedFKResult* tip = nullptr;  ///< the loaded solution (valid until the next call)
  };

  /// Keeps no reference to `robot` (it solves its own copy, loaded_description()).
  /// Throws std::invalid_argument for settings that validate() or
  /// loaded_description() refuse.
  TipLoadModel(const Robot& robot, const TipLoadSettings& settings, LoadedFKSettings fk_settings = {});
  const TipLoadSettings& settings() const { return settings_; }
  const Robot& robot() const { return *robot_; }

  /// Joints q (finite, num_joints values). `warm`: start from the last call's
  /// solution and contact force (false: from the unloaded solution and no
  /// contact). Never throws for finite q; allocates nothing.
  const Result& solve(const double* q, bool warm);

  /// Contact iteration: converged when |f - k max(0, penetration)| <= k * this
  /// (m) + 1e-12 N; at most `kMaxContactIterations` loaded solves.
  static constexpr double kContactTolerance = 1e-10;
  static constexpr int kMaxContactIterations = 40;

 private:
  void measure_stability(Result& r);
  TipLoadSettings settings_;
  std::unique_ptr<Robot> robot_;
  LoadedForwardKinematics fk_;
  LoadedDerivatives derivatives_;
  Result result_;
  double last_contact_force_ = 0.0;
};

/// The loop's force feedback under `mode`: `position` = gain * (slave - master),
/// `tip` = feedback_scale * tip_force, each saturated at `limit` (N) along its
/// direction, or (kBoth) the sum of the two, saturated again. False, and zero
/// force, when an input is not finite.
bool loop_feedback_force(ForceFeedback mode, const Vec3& slave, const Vec3& master, double gain,
                         const Vec3& tip_force, double feedback_scale, double limit, Vec3& force) noexcept;

/// "position_error", "tip_load", "both".
const char* force_feedback_name(ForceFeedback mode) noexcept;
/// The mode named `name` (force_feedback_name's); false for any other name.
bool force_feedback_from_name(const std::string& name, ForceFeedback& mode) noexcept;

}  // namespace ctrkit::control
