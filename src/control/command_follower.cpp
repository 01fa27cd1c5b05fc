#include "ctrkit/control/command_follower.hpp"
#include "ctrkit/input_error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "ctrkit/control/safety.hpp"
#include "ctrkit/control/safety_flags.hpp"
#include "ctrkit/small_matrix.hpp"

namespace ctrkit::control {
namespace {

void record(const CommandFollower& f, const IKResult& res, std::uint32_t safety, int nj, FollowRecord& rec) {
  const ClearancePoint* c = const_cast<CommandFollower&>(f).ik().answer_clearance();
  rec.clearance = c != nullptr ? c->clearance : std::numeric_limits<double>::quiet_NaN();
  for (int j = 0; j < nj; ++j) rec.q_desired[j] = f.q_desired()[j];
  copy3(f.target_position(), rec.target_p);
  copy3(f.target_tangent(), rec.target_t);
  rec.position_error = res.position_error;
  rec.angle_error = res.angle_error;
  rec.evaluations = res.evaluations;
  rec.iterations = res.iterations;
  rec.status = static_cast<int>(res.status);
  rec.safety = safety;
}

void check_budgets(const int* max_evaluations, std::size_t count) {
  for (std::size_t r = 0; r < count; ++r)
    if (max_evaluations[r] < 1 || max_evaluations[r] > 100000)
      throw InputError("max_evaluations must be in [1, 100000], got " +
                                  std::to_string(max_evaluations[r]) + " for command " + std::to_string(r));
}

}  // namespace

void CommandFollower::reset(const double* q) {
  for (int j = 0; j < robot_.num_joints(); ++j) q_des_[j] = q[j];
  have_target_ = false;
}

void CommandFollower::copy_state_from(const CommandFollower& other) {
  for (int j = 0; j < kMaxJoints; ++j) q_des_[j] = other.q_des_[j];
  copy3(other.target_p_, target_p_);
  copy3(other.target_t_, target_t_);
  have_target_ = other.have_target_;
}

std::uint32_t CommandFollower::follow(const double* mp, const double* mt, const IKBudget& budget,
                                      const IKResult*& result) {
  const int nj = robot_.num_joints();
  const double dt = 1.0 / settings_.rate_hz;
  std::uint32_t safety = 0;
  Vec3 want(mp[0], mp[1], mp[2]), want_t = Vec3(mt[0], mt[1], mt[2]).normalized();
  if (have_target_) {
    const Vec3 cur(target_p_[0], target_p_[1], target_p_[2]), cur_t(target_t_[0], target_t_[1], target_t_[2]);
    safety |= rate_limit(cur, cur_t, settings_.max_tip_speed * dt, settings_.max_tangent_rate * dt, want, want_t);
  }
  const IKResult& res = ik_.solve(want, want_t, q_des_, budget);
  result = &res;
  // With an anatomy: an answer the IK could not move clear is not commanded; one at
  // the wall (within the fixture range of the IK's margin) that does not reach the
  // target is the virtual fixture's: commanded however far the target lies beyond.
  const AnatomySettings& a = settings_.anatomy;
  const ClearancePoint* c = ik_.answer_clearance();
  const bool unclear = c != nullptr && !(c->clearance >= a.clearance);
  const bool at_wall = c != nullptr && c->clearance < a.clearance + a.command_margin + a.fixture_range;
  if (res.status == IKStatus::kInvalid || !all_finite(res.q, nj) || !std::isfinite(res.position_error)) {
    safety |= kSafetyIkFailed;
  } else if (unclear) {
    safety |= kSafetyClearance;
  } else if (res.position_error > settings_.workspace_tolerance && !at_wall) {
    safety |= kSafetyWorkspace;  // hold the last reachable target
  } else if (!ik_.in_domain(res.q)) {
    safety |= kSafetyOutOfDomain;  // a fitted model's extrapolation: never commanded
  } else {
    if (at_wall && res.status != IKStatus::kConverged) safety |= kSafetyFixture;
    for (int j = 0; j < nj; ++j) q_des_[j] = res.q[j];
    for (int k = 0; k < 3; ++k) {
      target_p_[k] = want[k];
      target_t_[k] = want_t[k];
    }
    have_target_ = true;
  }
  return safety;
}

void apply_anatomy(CycleIK& ik, const LoopSettings& s) {
  const AnatomySettings& a = s.anatomy;
  if (a.anatomy == nullptr) return;
  ClearanceSettings cs;
  cs.sample_spacing = a.sample_spacing;
  cs.coarse_spacing = std::max(cs.coarse_spacing, a.sample_spacing);
  ik.set_anatomy(a.anatomy, a.clearance + a.command_margin, cs);
}

FollowerSimulation::FollowerSimulation(const Robot& robot, const LoopSettings& settings, const double* q0)
    : robot_(robot), settings_(settings), exact_(std::make_unique<ExactCycleIK>(robot)) {
  validate(settings_);
  apply_anatomy(*exact_, settings_);
  follower_ = std::make_unique<CommandFollower>(robot_, *exact_, settings_);
  follower_->reset(q0);
}

FollowerSimulation::FollowerSimulation(const TipModel& model, const LoopSettings& settings, const double* q0)
    : robot_(model.robot()), model_(&model), settings_(settings), fitted_(std::make_unique<ModelCycleIK>(model)) {
  validate(settings_);
  apply_anatomy(*fitted_, settings_);  // refused: the fitted model has no backbone
  follower_ = std::make_unique<CommandFollower>(robot_, *fitted_, settings_);
  follower_->reset(q0);
}

FollowerSimulation::FollowerSimulation(const FollowerSimulation& other)
    : robot_(other.robot_), model_(other.model_), settings_(other.settings_) {
  if (other.exact_) {
    exact_ = std::make_unique<ExactCycleIK>(robot_);
    apply_anatomy(*exact_, settings_);
    ExactIKState state;
    other.exact_->save(state);
    exact_->restore(state);
    follower_ = std::make_unique<CommandFollower>(robot_, *exact_, settings_);
  } else {
    fitted_ = std::make_unique<ModelCycleIK>(*model_);  // the model IK carries nothing from cycle to cycle
    follower_ = std::make_unique<CommandFollower>(robot_, *fitted_, settings_);
  }
  follower_->copy_state_from(*other.follower_);
}

FollowerSimulation::~FollowerSimulation() = default;

bool FollowerSimulation::warm_start(const double* twist) {
  return exact_ && exact_->warm_start(follower_->q_desired(), twist);
}

const double* FollowerSimulation::twist() const { return exact_ ? exact_->ik().current_twist() : nullptr; }

void FollowerSimulation::run(const int* max_evaluations, const double* commands, std::size_t count,
                             FollowRecord* out) {
  check_budgets(max_evaluations, count);
  const int nj = robot_.num_joints();
  for (std::size_t r = 0; r < count; ++r) {
    const IKResult* res = nullptr;
    const double* c = commands + 6 * r;
    const std::uint32_t safety = follower_->follow(c, c + 3, IKBudget{max_evaluations[r], 0.0}, res);
    record(*follower_, *res, safety, nj, out[r]);
  }
}

void simulate_following(const Robot& robot, CycleIK& ik, const LoopSettings& settings, const int* max_evaluations,
                        const double* commands, std::size_t count, const double* q0, FollowRecord* out) {
  validate(settings);
  check_budgets(max_evaluations, count);
  CommandFollower f(robot, ik, settings);
  f.reset(q0);
  const int nj = robot.num_joints();
  for (std::size_t r = 0; r < count; ++r) {
    const IKResult* res = nullptr;
    const std::uint32_t safety = f.follow(commands + 6 * r, commands + 6 * r + 3, IKBudget{max_evaluations[r], 0.0}, res);
    record(f, *res, safety, nj, out[r]);
  }
}

}  // namespace ctrkit::control
