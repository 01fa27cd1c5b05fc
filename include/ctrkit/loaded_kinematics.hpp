// Forward kinematics under a tip wrench (docs/loads.md).
//
// A force F and a moment M, both in the base frame, act at the tip (M about the
// tip point). The internal force is F everywhere and the internal moment is
// M + (p_tip - p(s)) x F; loaded_rhs.hpp has the equations. We keep the tip
// initial-value pass of the unloaded solver (integrate from the tip back to the
// proximal ends, accumulating G(s) = g(s)^-1 g(tip)): it needs no storage, it
// reproduces the unloaded solution at zero load, and the tip conditions (each
// tube's distal angle, zero torsional moment, the wrench) are all set there
// except one: the load is given in the base frame, and the tip's orientation is
// known only when the pass reaches the base. So the tip's Bishop frame R_tip joins
// the distal angles as unknowns of Newton shooting:
//
//   unknowns  psi_1..psi_n (distal angles), R_tip (3, a rotation-vector update)
//   residual  theta_i(d_i) - theta_i,joint (n),  log R(0) (3): the pass must
//             arrive at the base frame.
//
// Under load theta_1 is no rigid motion (the load does not turn with the robot),
// so psi_1 is free; l_1 still translates the robot along z. Jacobians come from
// the variational equations integrated by the same RK4 steps; joint Jacobians,
// compliance and the stability measure follow by the implicit-function theorem
// through the converged shooting.
#pragma once

#include <memory>
#include <vector>

#include "ctrkit/loaded_rhs.hpp"
#include "ctrkit/shape.hpp"
#include "ctrkit/small_matrix.hpp"

namespace ctrkit {

class ForwardKinematics;

/// Most arc lengths LoadedForwardKinematics::backbone_jacobians takes in one call.
inline constexpr int kMaxBackbonePoints = 8;

/// Most unknowns of the loaded shooting: a distal angle per tube and the tip orientation.
inline constexpr int kMaxLoadedUnknowns = kMaxTubes + 3;

/// A wrench at the tip: force (N) and moment about the tip point (N m), base frame.
struct TipWrench {
  Vec3 force = Vec3::Zero();
  Vec3 moment = Vec3::Zero();
  bool is_zero() const { return force.isZero(0.0) && moment.isZero(0.0); }
};

/// Refuses (InputError, naming the robot and the units to check) a tip load that no
/// elastic tube of the robot carries: F L^2 / EI or M L / EI beyond 1e4, EI summed
/// over every tube's stiffest section, L the longest tube. LoadedForwardKinematics
/// checks every load so; a plant's load is checked so when its model is built.
void check_tip_load(const Robot& robot, const TipWrench& load);

/// The bending strain superelastic NiTi recovers (8 %): LoadedFKSettings::max_strain.
inline constexpr double kNiTiRecoverableStrain = 0.08;

struct LoadedFKSettings {
  IntegrationSettings integration;
  /// Converged when every residual (rad: the joint angles, the base orientation)
  /// is below this: the unloaded FK's default. It moves the tip by a few 1e-12 m,
  /// a thousandth of the integration's error; each 10x tighter costs most of a pass.
  double tolerance = 1e-10;
  /// Newton steps per load level.
  int max_iterations = 30;
  /// Load levels of the continuation (0 -> full load) used when Newton from the
  /// start does not converge; the level step halves on failure, doubles on success.
  int max_load_levels = 64;
  /// Integration passes one solve may spend, all starts and levels together: a
  /// bound on its time whatever the load (a load far beyond the tubes' bending
  /// scale, e.g. a unit mistake, would otherwise run levels x iterations x line
  /// search, minutes). A solve that reaches it ends not converged.
  int max_passes = 4000;
  /// Integration steps one solve may spend, all passes together: the bound on its
  /// time that max_passes is not, since a pass's steps grow with the load (the
  /// load's curvature sets the step). A solve that reaches it ends not converged.
  double max_steps = 2e6;
  /// A start without a previous solution (cold) takes the unloaded solution from
  /// ForwardKinematics' cold solve, with its branch search here (the solution
  /// `ctrkit fk` gives) or, off, its Newton solve from the untwisted tubes (cheaper,
  /// but it may miss a solution the search finds; calibration turns it on); then
  /// the whole load at once, or if that fails in 8 Newton steps, the load in levels.
  bool cold_search = false;
  /// Largest bending strain a loaded solution may have at a tube's outer surface
  /// (OD / 2 x the change of its curvature from its precurvature), in [0, 1]; 0: no
  /// limit. The default is the strain superelastic NiTi recovers, kNiTiRecoverableStrain:
  /// beyond it the tube deforms for good, so the model's solution is not physical. A
  /// continuation level beyond it ends the solve (overstrained, not converged): the
  /// whole load strains further. Tubes without an outer diameter have no strain.
  double max_strain = kNiTiRecoverableStrain;
  /// A cold start under load first solves on an integration grid this many times
  /// coarser (`max_step` and `max_turn` times it; a requested `tolerance` times its
  /// fourth power), where a pass costs a fraction, then refines that solution on the
  /// settings' grid from the coarse Newton Jacobian (a few plain passes: the grids'
  /// solutions differ by the coarse integration error). The solution is the fine
  /// grid's, to the same tolerance. The coarse grid only tries the whole load from the
  /// unloaded solution (at most 8 Newton steps); where that or the refinement fails,
  /// the cold start runs on the fine grid as without it. Not used with cold_search
  /// (the branch search chooses on the fine grid). 1: off. In [1, 64].
  int cold_coarsening = 8;
};

struct LoadedFKResult {
  /// Tip frame in the base frame: the tip tube's material frame; z = tangent.
  Transform tip;
  bool converged = false;
  int iterations = 0;   ///< Newton steps, all load levels
  int passes = 0;       ///< integration passes (cost measure)
  double steps = 0;     ///< integration steps of those passes (cost measure)
  int load_levels = 0;  ///< load levels solved (1: the load directly)
  double residual = 0;  ///< max residual at the end, rad
  /// Twist of each tube, theta_i(d_i) - theta_i(distal end), rad (warm-start state).
  double twist[kMaxTubes] = {};
  /// Angle of each tube at its distal end from the tip's Bishop frame, rad.
  double distal_angle[kMaxTubes] = {};
  /// The tip's Bishop frame in the base frame (the orientation unknown).
  Mat3 tip_bishop = Mat3::Identity();
  /// The shooting residual's derivative with respect to the unknowns (distal angles,
  /// tip rotation) at or near the solution, newton_size x newton_size column-major
  /// (newton_size = tubes + 3; 0: none kept). A warm start near this solution takes
  /// its first Newton steps with it and the secant update, saving the pass with the
  /// variational equations that costs three plain passes. derivatives() replaces it
  /// with the exact one at the solution (its pass has those columns).
  int newton_size = 0;
  double newton_jacobian[kMaxLoadedUnknowns * kMaxLoadedUnknowns] = {};
  /// Internal moment at s = 0 (base frame): what the base must hold.
  Vec3 base_moment = Vec3::Zero();
  /// The load this solves, and tube 1's joint rotation (warm starts turn the
  /// guess with it).
  TipWrench load;
  double theta1 = 0.0;
  /// The largest bending strain of the solution, OD / 2 x |curvature - precurvature| at a
  /// tube's outer surface, with the 0-based tube and the arc length (m) where it is. A
  /// solve that ends short of the whole load gives that of the part of the load solved
  /// last (the whole load strains more). NaN (tube -1) when no tube gives its outer
  /// diameter, or when no part of the load was solved.
  double max_strain = 0.0;
  int strain_tube = -1;
  double strain_s = 0.0;
  /// A load (not the unloaded robot) strains a tube beyond LoadedFKSettings::max_strain:
  /// the solution is not physical (with converged false when it stopped the continuation).
  bool overstrained = false;
  /// The part of the load solved: 1 when converged, else the continuation's last level
  /// (0: not even a part of it).
  double load_fraction = 0.0;
  Vec3 position() const { return tip.p; }
  Vec3 tangent() const { return tip.R.col(2); }
};

/// What LoadedForwardKinematics::derivatives computes.
enum LoadedDerivative : unsigned {
  kJointJacobian = 1u << 0,  ///< d(tip) / d(joints)
  kCompliance = 1u << 1,     ///< d(tip) / d(wrench)
  kStability = 1u << 2,      ///< the elastic stability measure
};

/// Derivatives at a solution. A tip change is (displacement x, y, z in m;
/// rotation vector in rad), both in the base frame.
struct LoadedDerivatives {
  /// 6 x num_joints, row-major: d(tip) / d(q_j). Where a moving section boundary
  /// or tube end meets another break, a translation column is the derivative for
  /// increasing q_j (the tip is only piecewise smooth in a translation).
  double joint_jacobian[6 * kMaxJoints] = {};
  /// 6 x 6, row-major: rows the tip change, columns F x, y, z, M x, y, z.
  double compliance[36] = {};
  /// min over s of det X(s), where X(s) is the Jacobi matrix of the configuration
  /// at s (tube angles, backbone orientation) with respect to the tip unknowns
  /// (distal angles, tip orientation); X = I at the tip. > 0: no conjugate point
  /// (stable). With no load, det X(s) = det(d alpha / d psi) along s.
  double stability = 0.0;
  /// Arc length of that minimum, m.
  double stability_s = 0.0;
  /// det X at the lowest proximal end: the determinant of the shooting map.
  double base_determinant = 0.0;
};

/// A change of one section's parameters: bending stiffness EI and torsional
/// stiffness GJ (N m^2), precurvature (1/m). Directions of the robot's section
/// parameters are arrays of these, one per section: tubes outermost first, each
/// tube's sections from its proximal end.
struct SectionChange {
  double bending_stiffness = 0.0;
  double torsional_stiffness = 0.0;
  double curvature = 0.0;
};

/// Newton shooting under load; reuse one object for a sequence of solves.
class LoadedForwardKinematics {
 public:
  /// A robot with relative stiffness can be solved without load only (no
  /// compliance either): solve() and derivatives() say so.
  explicit LoadedForwardKinematics(const Robot& robot, LoadedFKSettings settings = {});
  ~LoadedForwardKinematics();
  LoadedForwardKinematics(const LoadedForwardKinematics&) = delete;
  LoadedForwardKinematics& operator=(const LoadedForwardKinematics&) = delete;

  const Robot& robot() const { return *robot_; }
  const LoadedFKSettings& settings() const { return settings_; }

  /// Solves for joints q (num_joints values) under `load`. `start` (a previous
  /// result, e.g. last()) warm-starts Newton from its twists and tip orientation,
  /// and from its Newton Jacobian when it has one and the start's residual is small;
  /// nullptr starts from the unloaded solution. When Newton from the start fails,
  /// the load is applied in levels (continuation). Throws InputError
  /// for non-finite joints or load. Allocates nothing.
  const LoadedFKResult& solve(const double* q, const TipWrench& load,
                              const LoadedFKResult* start = nullptr);
  const LoadedFKResult& solve_warm(const double* q, const TipWrench& load) {
    return solve(q, load, &last_);
  }
  const LoadedFKResult& last() const { return last_; }

  /// Derivatives at the last solution: one pass with the variational equations,
  /// then the implicit-function theorem. Allocates nothing.
  void derivatives(unsigned what, LoadedDerivatives& out);

  /// Takes a zero-load solution found by the unloaded shooting (ForwardKinematics,
  /// the same model) as the last solution, so that derivatives() can follow without
  /// a loaded solve: joints q, distal angles `psi` measured from the tip's Bishop
  /// frame, that frame `tip_bishop` in the base frame, and the tip. For the exact
  /// IK (exact_ik.cpp), which solves with the faster unloaded solver. Allocates
  /// nothing.
  void adopt_unloaded(const double* q, const double* psi, const Mat3& tip_bishop, const Transform& tip);

  /// d(tip)/d(t) at the last solution for `count` directions of the section
  /// parameters (direction k: the `count` arrays of SectionChange, one entry per
  /// section, are consecutive in `directions`). `dtip`: 6 x count, row-major, rows
  /// as in LoadedDerivatives. The same variational pass and implicit-function
  /// theorem (the exact derivative of the discrete map), in passes of up to
  /// kMaxLoadColumns - n - 3 directions. For calibration: allocates nothing, but
  /// is not meant for a control loop.
  void parameter_derivatives(const SectionChange* directions, int count, double* dtip);

  /// Joint Jacobians of backbone points at arc lengths s[0..count) (each in
  /// [0, s_max], count <= kMaxBackbonePoints) of the last solution: dp(s_k)/dq, the
  /// point in the base frame at a fixed arc length, 3 x num_joints row-major each,
  /// consecutive in `jacobian`. The joint Jacobian's pass (derivatives) on the
  /// segments with a break at each point, where the backbone's variation is read:
  /// g(s) = g(tip) G(s)^-1 moves by eta(0) - Ad_g(s) eta(s); then the
  /// implicit-function theorem as for the tip. A point on a moving tube end (a tube
  /// end or section boundary) moves with it. `tip` (may be null) receives the tip's
  /// joint Jacobian from the same pass. Allocates nothing.
  void backbone_jacobians(const double* s, int count, double* jacobian, LoadedDerivatives* tip = nullptr);

  /// Backbone frames at arc lengths s (each in [0, s_max]) of the last solution,
  /// rerun with breaks there (exact samples of the model, not interpolations).
  std::vector<BackboneFrame> shape(const std::vector<double>& s);

  /// Segments of the last solve.
  const SegmentTable& segments() const { return table_; }

  struct Work;  // integration memory, defined in the source

 private:
  struct Columns;
  struct PassOutput;
  struct Implicit;
  void implicit_system(const Columns& cols, Implicit& sys) const;
  void residual_columns(const Columns& cols, const Mat3& tip_bishop, int count, double* out) const;
  void joint_columns(Columns& cols, int first, double* dl1) const;
  void emit_joint_jacobian(const Columns& cols, int first, const double* dl1, LoadedDerivatives& d);
  void set_offsets(const double* offset);
  void boundary_motion(const SegmentTable& table, const Columns& columns);
  void pass(const SegmentTable& table, const double* psi, const Mat3& tip_bishop,
            const TipWrench& load, bool closed_form, const Columns* columns, PassOutput& out,
            ShapeRecorder* recorder = nullptr, bool stability = false, bool strain = false);
  void evaluate(const double* psi, const Mat3& tip_bishop, const TipWrench& load,
                double* residual, double* jacobian, bool strain = false);
  // Newton shooting from (psi, tip_bishop); max_iterations < 0: the settings'.
  // `start_jacobian` (column-major, or null): the residual's derivative near the
  // start, used instead of a pass with the variational equations when the start's
  // residual is small. A converged solve leaves its Jacobian in last_.
  bool newton(const TipWrench& load, double* psi, Mat3& tip_bishop, int max_iterations = -1,
              const double* start_jacobian = nullptr);
  bool out_of_passes() const {
    return last_.passes >= settings_.max_passes || last_.steps >= settings_.max_steps;
  }
  template <class Emit>
  void implicit(const Columns& cols, int first, int count, Emit emit);

  const Robot* robot_;
  LoadedFKSettings settings_;
  SegmentTable table_;
  double offset_[kMaxTubes] = {};
  bool built_ = false;
  double target_[kMaxTubes] = {};
  double psi_[kMaxTubes] = {};
  double l1_ = 0.0;
  // The load check's bending scale (robot constants, set once): EI summed over
  // every tube's stiffest section, N m^2, and the longest tube, m.
  double scale_ei_ = 0.0, scale_length_ = 0.0;
  // Outer radius of each tube (0: not given) and whether any tube has one: the strain.
  double radius_[kMaxTubes] = {};
  bool strain_known_ = false;
  LoadedFKResult last_;
  std::unique_ptr<Work> work_;
  std::unique_ptr<ForwardKinematics> unloaded_;  // the cold start (with the branch search: settings_.cold_search)
  std::unique_ptr<LoadedForwardKinematics> coarse_;  // the coarse grid's solver (cold_coarsening > 1)
  // The coarse grid's solver only tries the whole load from the unloaded solution: a load
  // that needs levels is the fine grid's to solve, and a failed coarse try costs little.
  bool direct_only_ = false;
};

}  // namespace ctrkit
