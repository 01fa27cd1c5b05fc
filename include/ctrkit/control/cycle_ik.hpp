// The loop's inverse kinematics, as a strategy: each cycle the loop asks for
// joints that put the tip at (position, tangent), starting from the previous
// cycle's desired joints, within a budget. Implementations must not allocate or
// block; they report failure through IKResult::status (an exception is caught
// by the cycle, flagged and holds the robot, but is not the way to fail).
//
//   ModelCycleIK  damped Gauss-Newton on a fitted TipModel (inverse_kinematics.hpp)
//   ExactCycleIK  Levenberg-Marquardt on the exact model (exact_ik.hpp): no fit
//
// The loop needs no TipModel of its own.
#pragma once

#include <memory>

#include "ctrkit/clearance.hpp"
#include "ctrkit/exact_ik.hpp"
#include "ctrkit/inverse_kinematics.hpp"
#include "ctrkit/control/loop_settings.hpp"

namespace ctrkit::control {

class CycleIK {
 public:
  virtual ~CycleIK() = default;
  /// `seed`: num_joints values. The result stays valid until the next call.
  virtual const IKResult& solve(const Vec3& position, const Vec3& tangent, const double* seed,
                                const IKBudget& budget) = 0;
  /// A short name for telemetry and reports ("model", "exact", ...).
  virtual const char* name() const = 0;
  /// Whether the strategy's kinematics claim validity at joints q (num_joints
  /// values): a fitted model only inside its fitted domain (TipModel::in_domain);
  /// the exact model everywhere. The cycle holds an answer outside it
  /// (kSafetyOutOfDomain) rather than command what the model merely extrapolates.
  virtual bool in_domain(const double* /*q*/) const { return true; }
  /// Keep the backbone `clearance` (m) from `anatomy` (nullptr: none) in every answer
  /// (docs/clearance.md). The default refuses (std::invalid_argument): only a strategy
  /// that knows the backbone can (the fitted model has the tip alone).
  virtual void set_anatomy(std::shared_ptr<const Anatomy> anatomy, double clearance, const ClearanceSettings& settings);
  /// The clearance at the last answer, or nullptr without an anatomy.
  virtual const ClearancePoint* answer_clearance() const { return nullptr; }
};

/// The real-time model's IK. Keeps a reference to `model`: it must outlive this.
class ModelCycleIK final : public CycleIK {
 public:
  explicit ModelCycleIK(const TipModel& model, IKSettings settings = {}) : ik_(model, settings) {}
  const IKResult& solve(const Vec3& position, const Vec3& tangent, const double* seed,
                        const IKBudget& budget) override;
  const char* name() const override { return "model"; }
  bool in_domain(const double* q) const override { return ik_.model().in_domain(q); }
  /// The clock of the time budget (nullptr: the steady clock); tests inject a fake one.
  void set_clock(IKClock* clock) { ik_.set_clock(clock); }

 private:
  InverseKinematics ik_;
};

/// The exact model's IK: every cycle warm-started LM on the exact forward
/// kinematics (ExactIK) within the budget's evaluations (FK solves and analytic
/// Jacobian passes), and by default the stability margin kLoopStabilityMargin (no
/// joint vector below it is ever commanded). Keeps a reference to `robot`: it
/// must outlive this.
class ExactCycleIK final : public CycleIK {
 public:
  /// Default margin on the stability measure (LoadedDerivatives::stability, 1 at
  /// the tip, <= 0 unstable) for the loop.
  static constexpr double kLoopStabilityMargin = 1e-3;
  static ExactIKSettings loop_settings() {
    ExactIKSettings s;
    s.min_stability = kLoopStabilityMargin;
    s.step_ahead = true;
    return s;
  }
  explicit ExactCycleIK(const Robot& robot, ExactIKSettings settings = loop_settings()) : ik_(robot, settings) {}
  const IKResult& solve(const Vec3& position, const Vec3& tangent, const double* seed,
                        const IKBudget& budget) override;
  const char* name() const override { return "exact"; }
  void set_anatomy(std::shared_ptr<const Anatomy> anatomy, double clearance, const ClearanceSettings& settings) override;
  const ClearancePoint* answer_clearance() const override {
    return ik_.has_anatomy() ? &ik_.last_clearance() : nullptr;
  }
  const ExactIK& ik() const { return ik_; }
  /// ExactIK::warm_start: the next cycle from q starts on the branch of `twist`.
  bool warm_start(const double* q, const double* twist) { return ik_.warm_start(q, twist); }
  /// ExactIK::save / restore: the state the next cycle continues from.
  void save(ExactIKState& state) const { ik_.save(state); }
  void restore(const ExactIKState& state) { ik_.restore(state); }
  /// The clock of the time budget (nullptr: the steady clock); tests inject a fake one.
  void set_clock(IKClock* clock) { ik_.set_clock(clock); }

 private:
  ExactIK ik_;
};

}  // namespace ctrkit::control
