// Test doubles for the control core: an IK and a plant whose behaviour a test
// sets, so that cycles run deterministically on a fake clock.
#pragma once

#include <atomic>
#include <functional>
#include <stdexcept>

#include "ctrkit/control/cycle_ik.hpp"
#include "ctrkit/control/plant.hpp"
#include "../test_robots.hpp"

namespace ctrkit::testing {
using namespace ctrkit::control;

/// Mid-workspace joints of dupont2010 (+-5 mm moves reachable).
inline constexpr double kQ0[5] = {0.0, 1.5, 2.5, 0.02, -0.05};

/// An IK that returns the seed (or `answer`), converged, with a set error.
class FakeIK final : public CycleIK {
 public:
  const IKResult& solve(const Vec3& p, const Vec3& t, const double* seed, const IKBudget& b) override {
    ++calls;
    last_position = p;
    last_tangent = t;
    last_budget = b;
    if (throws) throw std::runtime_error("fake IK failure");
    for (int j = 0; j < kMaxJoints; ++j) result.q[j] = use_answer ? answer[j] : seed[j];
    result.status = status;
    result.position_error = error;
    result.iterations = 1;
    return result;
  }
  const char* name() const override { return "fake"; }
  bool in_domain(const double*) const override { return domain; }
  bool domain = true;  ///< what in_domain says (a fitted model's domain)
  int calls = 0;
  bool throws = false, use_answer = false;
  double answer[kMaxJoints] = {};
  double error = 0.0;
  IKStatus status = IKStatus::kConverged;
  Vec3 last_position = Vec3::Zero(), last_tangent = Vec3::UnitZ();
  IKBudget last_budget;
  IKResult result;
};

/// A plant that reports what the test puts in `state` and records commands.
class FakePlant final : public Plant {
 public:
  explicit FakePlant(int n) : n_(n) {}
  int num_joints() const override { return n_; }
  void prepare(const double* q0, double, double* q_now) override {
    for (int j = 0; j < n_; ++j) state.q[j] = q_now[j] = q0[j];
    state.valid = true;
  }
  void read(double, PlantState& out) override {
    if (throw_on_read) throw std::runtime_error("fake plant: read failed");
    out = state;
  }
  void write(double, double, const ActuatorCommand& c) override {
    last = c;
    ++writes;
  }
  PlantState state;
  ActuatorCommand last;
  int writes = 0;
  std::atomic<bool> throw_on_read{false};  // set by the test thread while the loop reads it

 private:
  int n_;
};

}  // namespace ctrkit::testing
