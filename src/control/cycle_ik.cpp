#include "ctrkit/control/cycle_ik.hpp"
#include "ctrkit/input_error.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace ctrkit::control {

void CycleIK::set_anatomy(std::shared_ptr<const Anatomy> anatomy, double, const ClearanceSettings&) {
  if (anatomy != nullptr)
    throw InputError(std::string("the ") + name() +
                                " IK cannot keep a clearance from an anatomy (it knows the tip, not the backbone): "
                                "use the exact model's IK");
}

void ExactCycleIK::set_anatomy(std::shared_ptr<const Anatomy> anatomy, double clearance,
                               const ClearanceSettings& settings) {
  ik_.set_clearance(clearance);
  ik_.set_anatomy(std::move(anatomy), settings);
}

const IKResult& ModelCycleIK::solve(const Vec3& position, const Vec3& tangent, const double* seed,
                                    const IKBudget& budget) {
  ik_.set_budget(std::min(std::max(budget.max_evaluations, 0), 100000), std::max(budget.max_microseconds, 0.0));
  return ik_.solve(position, tangent, seed);
}

const IKResult& ExactCycleIK::solve(const Vec3& position, const Vec3& tangent, const double* seed,
                                    const IKBudget& budget) {
  ik_.set_budget(std::min(std::max(budget.max_evaluations, 1), 100000), std::max(budget.max_microseconds, 0.0));
  return ik_.solve(position, tangent, seed);
}

}  // namespace ctrkit::control
