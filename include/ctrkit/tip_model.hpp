// The precomputed forward kinematics (paper III.A, eq. 7-8): each output of the
// reduced tip g1 (position x, y, z and tangent tx, ty, tz) is a tensor product of
// a truncated real Fourier series in every input angle alpha_i(0) and a 1-D basis
// in every free translation:
//   - "fourier": a Fourier series in 2 pi (d - origin) / wavelength (the paper's), or
//   - "spline": a cubic spline interpolating the fit's translation nodes, piecewise
//     between knots where the tip is only piecewise smooth (continuous there).
// Evaluation of the outputs and of their analytic Jacobian, for the reduced
// inputs and for the joints through eq. 6, is allocation-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ctrkit/lie_group.hpp"
#include "ctrkit/robot.hpp"

namespace ctrkit {

/// Number of outputs (p, t), stored contiguously per coefficient entry: the
/// evaluation is bound by memory traffic, so every byte read counts.
inline constexpr int kModelOutputs = 6;

/// Largest model: coefficient values in all (2 GiB of float64), and functions in
/// the angle basis (which sizes the evaluator's scratch memory). Products of basis
/// sizes are checked against these in 64-bit arithmetic, so no count can wrap.
inline constexpr std::int64_t kMaxModelCoefficients = std::int64_t{1} << 28;
inline constexpr std::int64_t kMaxAngleBasisSize = std::int64_t{1} << 20;

/// The basis of one free translation input.
struct TranslationBasis {
  enum class Kind { kSpline, kFourier };
  Kind kind = Kind::kSpline;
  /// Spline: the pieces, each a list of ascending nodes (m); consecutive pieces
  /// share their boundary node (a knot). Coefficient blocks per piece: the node
  /// values, then the spline's second derivatives at the nodes.
  std::vector<std::vector<double>> pieces;
  /// Fourier: order q, wavelength (m) and origin (m) of the argument.
  int order = 0;
  double wavelength = 0.0;
  double origin = 0.0;

  int num_blocks() const;
  /// Largest number of blocks active at one point.
  int max_active() const;
  /// Blocks active at x with their weights and d(weight)/dx; returns the count.
  int active(double x, int* block, double* weight, double* dweight) const;
  /// Throws std::invalid_argument when the basis is malformed.
  void validate(const std::string& where) const;
};

struct TipModelSpec {
  std::vector<int> angle_orders;               ///< one per alpha_2..alpha_n
  std::vector<TranslationBasis> translations;  ///< one per free translation joint
};

class TipModel {
 public:
  /// `coefficients`: num_blocks x angle_basis_size x kModelOutputs values.
  /// Throws std::invalid_argument when sizes or the spec do not fit the robot.
  TipModel(Robot robot, TipModelSpec spec, std::vector<double> coefficients);

  const Robot& robot() const { return robot_; }
  const TipModelSpec& spec() const { return spec_; }
  int num_angles() const { return static_cast<int>(spec_.angle_orders.size()); }
  int num_translations() const { return static_cast<int>(spec_.translations.size()); }
  int num_inputs() const { return num_angles() + num_translations(); }
  /// Product of (2 q_i + 1) over the angles.
  int angle_basis_size() const { return angle_size_; }
  /// Product of the translation bases' block counts.
  int num_blocks() const { return num_blocks_; }
  /// Coefficients per output.
  long coefficients_per_output() const { return static_cast<long>(angle_size_) * num_blocks_; }
  const std::vector<double>& coefficients() const { return coef_; }
  const std::vector<int>& block_strides() const { return block_stride_; }

 private:
  Robot robot_;
  TipModelSpec spec_;
  std::vector<double> coef_;
  int angle_size_ = 1, num_blocks_ = 1;
  std::vector<int> block_stride_;
};

/// Scratch memory and the evaluation routines for one model. Not thread-safe:
/// give each thread its own evaluator.
class TipModelEvaluator {
 public:
  explicit TipModelEvaluator(const TipModel& model);
  const TipModel& model() const { return *model_; }

  /// Reduced model g1: inputs alpha_2..n and the free translations' offsets d.
  /// out = (p, t) with t normalised; jac (when non-null) = d out / d inputs,
  /// row-major 6 x num_inputs().
  void reduced(const double* alpha, const double* translation, double* out, double* jac);

  /// Full model g0 via eq. 6 from joints q (robot joint order). jac (when
  /// non-null) = d out / d q, row-major 6 x num_joints.
  void joints(const double* q, double* out, double* jac);

 private:
  const TipModel* model_;
  int slot_len_ = 0;             // angle_size / (2 q_last + 1) * stride
  std::vector<double> slots_;    // (1 + inputs) partial contractions: value, then derivatives
  std::vector<double> spare_;    // the same, for the next contraction step
  std::vector<double> big_;      // one block's first contraction: value and d/d alpha_last
  std::vector<double> fourier_;    // per angle: 2 x (2q+1): values, derivatives
  std::vector<int> active_block_;  // per translation: max_active
  std::vector<double> active_w_, active_dw_;
  std::vector<double> jac_reduced_;
  // Joint mapping (eq. 6)
  std::vector<int> free_joint_;      // joint index of each free translation
  std::vector<char> free_relative_;  // whether it is relative to tube 1
  int base_joint_ = -1;
};

}  // namespace ctrkit
