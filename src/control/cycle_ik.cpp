#include "ctrkit/control/cycle_ik.hpp"

#include <algorithm>

namespace ctrkit::control {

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
