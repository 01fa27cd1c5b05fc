// Robot description: tubes made of constant sections, and the joints that move them.
//
// Conventions (docs/design.md, docs/robot-format.md): SI units; tubes numbered
// outermost first; arc length s = 0 at the proximal end of tube 1, or at the front
// plate when the robot has one; at zero rotation every tube bends toward +x.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "ctrkit/input_error.hpp"

namespace ctrkit {

/// Largest number of tubes a robot may have. The solvers keep per-tube state in
/// fixed-size arrays of this length so that no hot path allocates.
inline constexpr int kMaxTubes = 8;

/// Largest translation magnitude (m) any solver accepts, limits or not: beyond
/// it no robot exists and the arithmetic would overflow.
inline constexpr double kMaxTranslation = 1e3;

/// Ranges a section must lie in. Below kMinSectionLength a section is shorter
/// than the solvers' resolution (breaks closer than 1e-12 m merge); the other
/// bounds keep every product and sum the solvers form finite. No real tube comes
/// near them.
inline constexpr double kMinSectionLength = 1e-9;   ///< m
inline constexpr double kMaxSectionLength = 100.0;  ///< m
inline constexpr double kMaxCurvature = 1e4;        ///< 1/m (radius 0.1 mm)
inline constexpr double kMinStiffness = 1e-20;      ///< N m^2 (or relative units)
inline constexpr double kMaxStiffness = 1e20;
/// Largest ratio between any two stiffnesses of one robot (bending or torsional).
inline constexpr double kMaxStiffnessRatio = 1e12;

/// A length of tube with constant precurvature and stiffness.
struct Section {
  double length = 0.0;               ///< m, > 0
  double curvature = 0.0;            ///< precurvature kappa, 1/m (0: straight)
  double bending_stiffness = 0.0;    ///< k_xy = E I, N m^2 (only ratios matter)
  double torsional_stiffness = 0.0;  ///< k_z = G J, N m^2
};

/// One tube; its sections are listed from its proximal end.
struct Tube {
  std::string name;
  std::vector<Section> sections;
  double outer_diameter = 0.0;  ///< m; 0 when not given (drawing only)
  double inner_diameter = 0.0;  ///< m; 0 when not given
  double length() const;
};

/// Rotation of one tube about the centreline at its proximal end.
struct RotationJoint {
  std::string name;
  double lower = -std::numeric_limits<double>::infinity();  ///< rad
  double upper = std::numeric_limits<double>::infinity();   ///< rad
};

/// Translation of a group of tubes that move together along z.
///
/// With `relative_to_tube1` false the value is the proximal-end position l of the
/// group in the base frame; with it true the value is the offset d = l - l_1 of the
/// group from tube 1's proximal end (a carriage riding on tube 1's carriage).
struct TranslationJoint {
  std::string name;
  std::vector<int> tubes;  ///< 0-based tube indices
  bool relative_to_tube1 = false;
  double lower = 0.0;  ///< m
  double upper = 0.0;  ///< m
};

/// Limits that couple the translations of neighbouring tubes i (outer) and i+1
/// (inner) whenever they are moved by different translation joints. l_i is the
/// position of tube i's proximal end (its carriage), L_i its length. A NaN
/// value means the limit is not enforced.
struct CoupledLimits {
  /// Carriage order and spacing: l_i - l_{i+1} >= carriage_spacing (m). The inner
  /// tube is longer and held further back; its carriage must not hit the outer's.
  double carriage_spacing = std::numeric_limits<double>::quiet_NaN();
  /// Distal ends: (l_{i+1} + L_{i+1}) - (l_i + L_i) >= distal_extension (m), so
  /// that a tube is never retracted fully into the one around it.
  double distal_extension = std::numeric_limits<double>::quiet_NaN();
};

/// Everything a robot file says, in SI units, before validation.
struct RobotDescription {
  std::string name;
  std::vector<Tube> tubes;                   ///< outermost first
  std::vector<RotationJoint> rotations;      ///< one per tube, same order
  std::vector<TranslationJoint> translations;
  /// A fixed front plate (clamp) at s = 0 that every tube passes through. Then
  /// translations give each tube's proximal-end position measured from the plate
  /// (usually negative), every portion at s < 0 is held straight and only twists,
  /// and no translation moves the robot rigidly. Without a plate s = 0 is tube 1's
  /// proximal end and tube 1's translation is a rigid motion of the whole robot.
  bool front_plate = false;
  CoupledLimits coupled;
  /// The stiffnesses are ratios to tube 1's first section (robot files with
  /// relative_EI), not N m^2. The unloaded model needs only ratios; an external
  /// load needs absolute stiffness, so the loaded solvers refuse such a robot.
  bool relative_stiffness = false;
  /// Inverse-kinematics scaling of the tangent error (m/rad, paper eq. 10); 0 = unset.
  double ik_gamma = 0.0;
};

/// Where every tube is for one joint vector.
///
/// Without a front plate: offset[i] = d_i = l_i - l_1 (offset[0] = 0) and l1 is the
/// rigid translation of the whole robot along the base z axis. With a front plate:
/// offset[i] = l_i, each tube's proximal-end position measured from the plate
/// (offset[0] may be nonzero, usually negative), and l1 = 0 (no rigid translation).
/// Either way the proximal end of tube i is at l1 + offset[i] in the base frame.
struct TubePlacement {
  double theta[kMaxTubes];  ///< rotation of each tube at its proximal end, rad
  double offset[kMaxTubes];  ///< tube i's proximal end at s = offset[i], m
  double l1 = 0.0;           ///< rigid translation along the base z axis, m (0 with a plate)
};

/// One coupled limit as a linear inequality on the joint vector:
/// sum_k coef[k] * q[joint[k]] >= bound (joints are indices into q).
struct CoupledConstraint {
  int count = 0;
  int joint[4] = {};
  double coef[4] = {};
  double bound = 0.0;
  int outer_tube = 0;    ///< 0-based index of the outer tube of the pair (inner = outer + 1)
  bool spacing = true;   ///< carriage_spacing (true) or distal_extension (false)
  double value(const double* q) const {
    double v = 0.0;
    for (int k = 0; k < count; ++k) v += coef[k] * q[joint[k]];
    return v;
  }
};

/// A validated robot. Joint vector layout: q = (theta_1 .. theta_n, then the
/// translation joints in the order of the description).
class Robot {
 public:
  /// Validates the description; throws InputError naming the field.
  explicit Robot(RobotDescription description);

  const RobotDescription& description() const { return desc_; }
  const std::string& name() const { return desc_.name; }
  int num_tubes() const { return static_cast<int>(desc_.tubes.size()); }
  int num_joints() const { return num_tubes() + static_cast<int>(desc_.translations.size()); }
  /// Number of translation joints that do not move tube 1: the reduced inputs
  /// of the tip model besides the angles.
  int num_free_translations() const { return static_cast<int>(free_translations_.size()); }
  /// Indices (into description().translations) of the free translations.
  const std::vector<int>& free_translations() const { return free_translations_; }
  /// Index of the translation joint that moves tube 1, or -1 when tube 1 is fixed.
  int base_translation() const { return base_translation_; }
  const Tube& tube(int i) const { return desc_.tubes[static_cast<size_t>(i)]; }
  std::string joint_name(int j) const;

  /// Maps a joint vector (num_joints() values) to tube placements. No checks.
  void place(const double* q, TubePlacement& out) const;
  /// Offsets d_i of the tubes for the reduced model (theta_1 = l_1 = 0) given the
  /// free translation values (num_free_translations() values).
  void reduced_offsets(const double* free_translation_values, double* offset) const;
  /// Empty when q is usable; otherwise a message naming the joint and the value
  /// (non-finite values, translations beyond kMaxTranslation, values outside the
  /// joint limits when enforced).
  std::string check_joints(const double* q, int count, bool enforce_limits = true) const;

  /// The coupled limits (RobotDescription::coupled) as linear inequalities on q,
  /// one per limit and neighbouring pair of tubes on different carriages.
  const std::vector<CoupledConstraint>& coupled_constraints() const { return coupled_; }
  /// Human-readable form of constraint k with the joint names ("l2 - l3 >= 0.01 m
  /// (carriage_spacing, tubes 2 and 3)").
  std::string describe_constraint(int k) const;
  /// Moves q (num_joints values) to the nearest joint vector (least squares in the
  /// translations; rotations clamped) inside the joint limits and the coupled
  /// limits. False only if that set is empty (validation refuses such robots).
  bool project_joints(double* q) const;
  /// True when the robot has a front plate (RobotDescription::front_plate).
  bool front_plate() const { return desc_.front_plate; }

 private:
  void build_coupled();
  std::vector<CoupledConstraint> coupled_;
  RobotDescription desc_;
  std::vector<int> tube_translation_;  // per tube: translation joint index or -1
  std::vector<int> free_translations_;
  int base_translation_ = -1;
};

}  // namespace ctrkit
