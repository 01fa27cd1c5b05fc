// The precomputed forward kinematics (paper III.A, eq. 7-8): each output of the
// reduced tip g1 (position x, y, z and tangent tx, ty, tz) is a tensor product of
// a truncated real Fourier series in every input angle alpha_i(0) and a 1-D basis
// in every free translation:
//   - "fourier": a Fourier series in 2 pi (d - origin) / wavelength (the paper's), or
//   - "spline": a cubic spline interpolating the fit's translation nodes, piecewise
//     between knots where the tip is only piecewise smooth (continuous there), or
//   - "linear": the piecewise-linear interpolant of the nodes (2 active blocks a
//     translation, so a product over several translations stays cheap to evaluate).
// The translation inputs may be linear combinations of the offsets (u = A (d - d0),
// e.g. differences of neighbouring carriages, where the tip's kinks are coordinate
// planes), and an input that moves the whole tip rigidly along z adds u_k e_z.
// The basis functions are defined once, here: the evaluator and the fit's design
// matrix (TipBasis, bound to Python) call the same routines.
// Evaluation of the outputs and of their analytic Jacobian, for the reduced
// inputs and for the joints through eq. 6, is allocation-free.
#pragma once

#include <cstddef>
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
  enum class Kind { kSpline, kFourier, kLinear };
  Kind kind = Kind::kSpline;
  /// Spline and linear: the pieces, each a list of ascending nodes (m); consecutive
  /// pieces share their boundary node (a knot). Spline coefficient blocks per piece:
  /// the node values, then the spline's second derivatives at the nodes. Linear:
  /// one block per node (each shared node once), its value.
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
  /// Throws InputError when the basis is malformed.
  void validate(const std::string& where) const;
  /// Whether the basis interpolates values at nodes (spline, linear): then a fit
  /// splits into one problem per node.
  bool interpolatory() const { return kind != Kind::kFourier; }
  /// Interpolatory bases: the nodes, each shared boundary node once.
  std::vector<double> nodes() const;
  /// Interpolatory bases: the blocks' coefficients as linear functions of the
  /// values at the nodes, row-major num_blocks() x nodes().size() (spline: the
  /// values, then the not-a-knot second derivatives of each piece). Throws for Fourier.
  std::vector<double> node_operator() const;
};

struct TipModelSpec {
  std::vector<int> angle_orders;               ///< one per alpha_2..alpha_n
  std::vector<TranslationBasis> translations;  ///< one per free translation joint
  /// The box of the model's translation inputs u the model was fitted on, per
  /// free translation (m). Empty: the nodes' range (interpolatory bases), else unbounded.
  std::vector<double> domain_lower, domain_upper;
  /// The linear change of translation coordinates: the model's translation inputs
  /// (the bases' variables, the domain's box) are u = A (d - d0), d the free
  /// translations' offsets (TipModel::offsets). `translation_matrix`: A, row-major
  /// nt x nt, invertible; `translation_origin`: d0 (nt). Both empty: u = d (identity).
  std::vector<double> translation_matrix, translation_origin;
  /// Per translation input: 1 when u_k moves the reduced tip rigidly along z
  /// (g1 = basis sum + u_k e_z: every tube moves with u_k and no section boundary
  /// crosses where bending starts; its basis is then constant). Empty: none.
  std::vector<char> translation_rigid;
};

/// Whether a spec changes the translation coordinates (a matrix, an origin or rigid inputs).
bool has_translation_map(const TipModelSpec& spec);
/// Throws InputError when the spec's translation map does not fit nt
/// translations (sizes, non-finite values, a singular matrix).
void validate_translation_map(const TipModelSpec& spec, std::size_t nt);

/// The basis of a TipModel without coefficients: the rows of the fit's design
/// matrix, computed by the same routines as the evaluation (so a fit and an
/// evaluation cannot disagree). Not for the real-time path (it allocates once).
class TipBasis {
 public:
  /// Throws InputError when the spec is malformed or too large.
  explicit TipBasis(TipModelSpec spec);
  const TipModelSpec& spec() const { return spec_; }
  int num_angles() const { return static_cast<int>(spec_.angle_orders.size()); }
  int num_translations() const { return static_cast<int>(spec_.translations.size()); }
  int angle_basis_size() const { return angle_size_; }
  int num_blocks() const { return num_blocks_; }
  /// Row-major strides of the block index over the translations (first slowest).
  const std::vector<int>& block_strides() const { return block_stride_; }
  /// The angle part: angle_basis_size() values prod_i f_i(alpha_i), first angle slowest.
  void angle_row(const double* alpha, double* row);
  /// One full row: num_blocks() x angle_basis_size() values, block-major (the
  /// coefficient layout), so row . coefficients[:, :, o] is output o before the
  /// tangent is normalised.
  void design_row(const double* alpha, const double* translation, double* row);

 private:
  TipModelSpec spec_;
  int angle_size_ = 1, num_blocks_ = 1;
  std::vector<int> block_stride_;
  std::vector<double> fourier_, weights_, dweights_, angles_;
  std::vector<int> active_;
};

class TipModel {
 public:
  /// `coefficients`: num_blocks x angle_basis_size x kModelOutputs values.
  /// Throws InputError when sizes or the spec do not fit the robot.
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

  /// The fitted box of the translation inputs u (m), one per free translation
  /// (spec().domain_*, else the nodes' range, else +-inf for a Fourier basis).
  const std::vector<double>& domain_lower() const { return domain_lo_; }
  const std::vector<double>& domain_upper() const { return domain_hi_; }
  /// The free translations' offsets d of joints q (eq. 6: relative to tube 1).
  void offsets(const double* q, double* d) const;
  /// The model's translation inputs u = A (d - d0) of joints q (u = d without a map).
  void inputs(const double* q, double* u) const;
  /// Whether the translation coordinates are changed (spec().translation_matrix or rigid inputs).
  bool mapped() const { return mapped_; }
  /// A (row-major nt x nt) and d0; the identity and zero without a map.
  const std::vector<double>& translation_matrix() const { return map_; }
  const std::vector<double>& translation_origin() const { return origin_; }
  /// Whether joints q lie in the fitted domain (to within 1e-9 m): u in the box
  /// and, with a map, each free translation that is a joint itself within its
  /// joint limits. Outside it the model extrapolates and claims nothing: use the
  /// exact model there.
  bool in_domain(const double* q) const;
  /// Joint of each free translation, and whether it is measured relative to tube 1.
  const std::vector<int>& free_joints() const { return free_joint_; }
  const std::vector<char>& free_relative() const { return free_relative_; }
  /// Joint index of the translation that moves tube 1 rigidly (eq. 6), or -1.
  int base_joint() const { return base_joint_; }

 private:
  Robot robot_;
  TipModelSpec spec_;
  std::vector<double> coef_;
  int angle_size_ = 1, num_blocks_ = 1;
  std::vector<int> block_stride_;
  std::vector<double> domain_lo_, domain_hi_;
  std::vector<double> map_, origin_;
  std::vector<char> rigid_;
  bool mapped_ = false;
  std::vector<int> free_joint_;
  std::vector<char> free_relative_;
  int base_joint_ = -1;
};

/// Tolerance of TipModel::in_domain (m).
inline constexpr double kDomainTolerance = 1e-9;

/// Scratch memory and the evaluation routines for one model. Not thread-safe:
/// give each thread its own evaluator.
class TipModelEvaluator {
 public:
  explicit TipModelEvaluator(const TipModel& model);
  const TipModel& model() const { return *model_; }

  /// Reduced model g1: inputs alpha_2..n and the model's translation inputs u
  /// (the offsets d without a translation map). out = (p, t) with t normalised;
  /// jac (when non-null) = d out / d inputs, row-major 6 x num_inputs().
  void reduced(const double* alpha, const double* translation, double* out, double* jac);

  /// Full model g0 via eq. 6 from joints q (robot joint order), through the
  /// translation map u = A (d - d0). jac (when non-null) = d out / d q, row-major
  /// 6 x num_joints (the chain rule through A).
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
};

}  // namespace ctrkit
