// The clearance of a robot from the anatomy (docs/clearance.md): the signed
// distance of every tube's outer surface from the anatomy's meshes over the whole
// backbone (s in [0, s_max]: each point's radius is the outer radius of the
// outermost tube present there), and its gradient with respect to the joints.
//
// The backbone: the exact model's centreline, recorded at every node of a shaped
// tip pass (every integration step, and every 5 mm of a closed-form helix) and read
// between nodes by cubic Hermite interpolation of positions and tangents. A tube
// is a union of balls of its outer radius along the centreline, so the clearance
// at s is the anatomy's signed distance at p(s) minus that radius.
//
// Sampling: screened at `coarse_spacing`; an interval [a, b] whose clearance
// cannot drop below the caller's threshold (f >= (f_a + f_b - L |b - a|) / 2, the
// distance being L-Lipschitz: L = 1 exact, sqrt(3) on the grid) is not looked at
// again; the others are sampled every `sample_spacing`, and each local minimum is
// refined by a parabola through its neighbours. Tube ends are always samples.
//
// Joint gradient of a minimum at arc length s: n . dp(s)/dq, with n the unit
// gradient of the anatomy's distance at p(s) (the minimum over s makes the arc
// length's own variation vanish), dp(s)/dq from the exact model's derivative pass
// with a break at s (LoadedForwardKinematics::backbone_jacobians).
//
// Nothing allocates once the first evaluation has sized the buffers.
#pragma once

#include <memory>
#include <vector>

#include "ctrkit/anatomy.hpp"
#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/loaded_kinematics.hpp"

namespace ctrkit {

/// Local minima of the clearance a result keeps (the constraint rows of an IK step).
inline constexpr int kMaxClearanceMinima = 4;

struct ClearanceSettings {
  double coarse_spacing = 4e-3;  ///< m: screening samples
  double sample_spacing = 1e-3;  ///< m: samples where the clearance may be below the threshold
  /// Distances from the meshes (the hierarchy), not the grid: for checks and
  /// planning; the grid (Anatomy::build_field) is the loop's.
  bool exact = false;
};

/// One point of the backbone's surface.
struct ClearancePoint {
  double clearance = 0.0;  ///< m: signed distance of the tube surface from the anatomy (< 0: through it)
  double s = 0.0;          ///< arc length, m
  int tube = -1;           ///< 0-based: the outermost tube present at s
  double radius = 0.0;     ///< its outer radius, m
  Vec3 point = Vec3::Zero();          ///< centreline point, base frame
  /// Unit gradient of the anatomy's signed distance at `point`: away from the wall.
  Vec3 normal = Vec3::Zero();
  Vec3 anatomy_point = Vec3::Zero();  ///< the nearest anatomy point
  Vec3 surface_point = Vec3::Zero();  ///< the tube surface point nearest the anatomy
  int mesh = -1;                      ///< which mesh (exact distances only)
};

struct ClearanceResult {
  bool valid = false;         ///< false: the backbone or the distances were not finite
  ClearancePoint closest;     ///< the smallest clearance found
  /// A bound the true clearance (of the sampled centreline) is not below: the
  /// smallest sample, or the Lipschitz bound of a screened interval.
  double lower_bound = 0.0;
  /// Local minima below the threshold, smallest first (closest is minima[0] then).
  int num_minima = 0;
  ClearancePoint minima[kMaxClearanceMinima];
  int samples = 0;            ///< distance evaluations
};

class BackboneClearance {
 public:
  /// Throws std::invalid_argument when a tube has no outer diameter or the
  /// settings are out of range. The anatomy must have a grid unless settings.exact.
  BackboneClearance(const Robot& robot, std::shared_ptr<const Anatomy> anatomy, ClearanceSettings settings = {});
  ~BackboneClearance();
  BackboneClearance(const BackboneClearance&) = delete;
  BackboneClearance& operator=(const BackboneClearance&) = delete;

  const Robot& robot() const { return *robot_; }
  const Anatomy& anatomy() const { return *anatomy_; }
  const ClearanceSettings& settings() const { return settings_; }

  /// The clearance of the solution `fk` solved last (at joints q): resolved to
  /// the sample spacing wherever it may be below `threshold` (m; +infinity:
  /// everywhere). Local minima below the threshold go to minima[].
  const ClearanceResult& evaluate(const ForwardKinematics& fk, const double* q, double threshold);
  const ClearanceResult& last() const { return result_; }

  /// d clearance / dq of the last result's minima (num_minima rows of num_joints,
  /// row-major, into `gradient`), from `lfk`, which must hold the same solution
  /// (LoadedForwardKinematics::adopt_unloaded). With `tip` non-null, the tip's
  /// joint Jacobian of the same pass goes there (as LoadedForwardKinematics::derivatives).
  void gradients(LoadedForwardKinematics& lfk, double* gradient, LoadedDerivatives* tip = nullptr);
  /// The same for `count` (<= kMaxClearanceMinima) points of an earlier result
  /// whose solution `lfk` holds (the exact IK keeps its points' minima).
  void gradients_of(LoadedForwardKinematics& lfk, const ClearancePoint* points, int count, double* gradient,
                    LoadedDerivatives* tip = nullptr) const;

  /// The backbone of the last evaluation at arc length s (its Hermite
  /// interpolation), for tests: position and unit tangent.
  void backbone_at(double s, Vec3& position, Vec3& tangent) const;

 private:
  struct Work;
  double distance(const Vec3& x, Vec3& normal, ClearancePoint* detail) const;
  double sample(double s, ClearancePoint* detail);
  void radius_at(double s, double& radius, int& tube) const;

  const Robot* robot_;
  std::shared_ptr<const Anatomy> anatomy_;
  ClearanceSettings settings_;
  double lipschitz_ = 1.0;
  std::unique_ptr<Work> work_;
  ClearanceResult result_;
};

/// The clearance as a function of the joints, for scripts and studies (the loop and
/// the exact IK keep their own solvers): the exact FK of q, then BackboneClearance on
/// its solution; the gradient from a zero-load solve of the loaded model.
class JointClearance {
 public:
  JointClearance(const Robot& robot, std::shared_ptr<const Anatomy> anatomy, ClearanceSettings settings = {})
      : fk_(robot), loaded_(robot), clearance_(robot, std::move(anatomy), settings) {}
  const BackboneClearance& clearance() const { return clearance_; }
  const Robot& robot() const { return clearance_.robot(); }
  /// The clearance at joints q (num_joints values, checked by the caller) below
  /// `threshold` (BackboneClearance::evaluate), or nullptr when the FK does not converge.
  const ClearanceResult* at(const double* q, double threshold);
  /// d clearance / dq of the minima at(q) found last (num_minima x num_joints into
  /// `gradient`); q must be the joints of that call.
  void gradients(const double* q, double* gradient);
  /// The smallest clearance of each of `rows` joint vectors (threshold +infinity),
  /// NaN where the FK does not converge.
  void smallest(const double* q, std::size_t rows, double* out);

 private:
  ForwardKinematics fk_;
  LoadedForwardKinematics loaded_;
  BackboneClearance clearance_;
};

}  // namespace ctrkit
