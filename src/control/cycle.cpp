#include "ctrkit/control/cycle.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "ctrkit/control/safety.hpp"
#include "../number_text.hpp"

namespace ctrkit {
namespace {

FKSettings fk_settings(const LoopSettings& s) {
  FKSettings f;
  f.max_iterations = s.fk_max_iterations;
  return f;
}

bool all_finite(const double* v, int n) {
  for (int k = 0; k < n; ++k)
    if (!std::isfinite(v[k])) return false;
  return true;
}

void copy3(const double* from, double* to) {
  for (int k = 0; k < 3; ++k) to[k] = from[k];
}

// Flags that stop the desired joints from following the master.
constexpr std::uint32_t kHoldsBeforeIk = kSafetyNoCommand | kSafetyPlantLost | kSafetyNotFinite |
                                         kSafetyFkNotConverged | kSafetyException | kSafetyLoadNotConverged |
                                         kSafetyUnstable;

LoadedFKSettings loaded_settings(const LoopSettings& s) {
  LoadedFKSettings f;
  f.max_iterations = s.fk_max_iterations;
  return f;
}

}  // namespace

void validate(const LoopSettings& s) {
  auto positive = [](const char* name, double v) {
    if (!std::isfinite(v) || !(v > 0))
      throw std::invalid_argument(std::string("loop settings: ") + name + " must be finite and > 0, got " +
                                  detail::format_g(v, 10));
  };
  if (!(s.rate_hz >= 10.0 && s.rate_hz <= 20000.0))
    throw std::invalid_argument("loop settings: loop rate must be in [10, 20000] Hz, got " + detail::format_g(s.rate_hz, 10));
  if (!(s.watchdog_s > 0.0) || !std::isfinite(s.watchdog_s))
    throw std::invalid_argument("loop settings: watchdog must be > 0 s, got " + detail::format_g(s.watchdog_s, 10));
  positive("max_tip_speed", s.max_tip_speed);
  positive("max_tangent_rate", s.max_tangent_rate);
  positive("workspace_tolerance", s.workspace_tolerance);
  positive("max_command_distance", s.max_command_distance);
  positive("force_limit", s.force_limit);
  positive("plant_timeout_s", s.plant_timeout_s);
  if (!std::isfinite(s.force_gain) || s.force_gain < 0)
    throw std::invalid_argument("loop settings: force_gain must be finite and >= 0, got " + detail::format_g(s.force_gain, 10));
  if (!std::isfinite(s.ik_budget_us) || s.ik_budget_us < 0)
    throw std::invalid_argument("loop settings: ik_budget_us must be finite and >= 0");
  if (s.ik_max_iterations < 1 || s.ik_max_iterations > 1000)
    throw std::invalid_argument("loop settings: ik_max_iterations must be in [1, 1000], got " +
                                std::to_string(s.ik_max_iterations));
  if (s.fk_max_iterations < 1 || s.fk_max_iterations > 1000)
    throw std::invalid_argument("loop settings: fk_max_iterations must be in [1, 1000], got " +
                                std::to_string(s.fk_max_iterations));
}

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
  if (res.status == IKStatus::kInvalid || !all_finite(res.q, nj) || !std::isfinite(res.position_error)) {
    safety |= kSafetyIkFailed;
  } else if (res.position_error > settings_.workspace_tolerance) {
    safety |= kSafetyWorkspace;  // hold the last reachable target
  } else if (!ik_.in_domain(res.q)) {
    safety |= kSafetyOutOfDomain;  // a fitted model's extrapolation: never commanded
  } else {
    for (int j = 0; j < nj; ++j) q_des_[j] = res.q[j];
    for (int k = 0; k < 3; ++k) {
      target_p_[k] = want[k];
      target_t_[k] = want_t[k];
    }
    have_target_ = true;
  }
  return safety;
}

void simulate_following(const Robot& robot, CycleIK& ik, const LoopSettings& settings, const int* max_evaluations,
                        const double* commands, std::size_t count, const double* q0, FollowRecord* out) {
  validate(settings);
  CommandFollower f(robot, ik, settings);
  f.reset(q0);
  const int nj = robot.num_joints();
  for (std::size_t r = 0; r < count; ++r) {
    const IKBudget budget{max_evaluations[r], 0.0};
    const IKResult* res = nullptr;
    FollowRecord& rec = out[r];
    rec.safety = f.follow(commands + 6 * r, commands + 6 * r + 3, budget, res);
    for (int j = 0; j < nj; ++j) rec.q_desired[j] = f.q_desired()[j];
    copy3(f.target_position(), rec.target_p);
    copy3(f.target_tangent(), rec.target_t);
    rec.position_error = res->position_error;
    rec.angle_error = res->angle_error;
    rec.evaluations = res->evaluations;
    rec.iterations = res->iterations;
    rec.status = static_cast<int>(res->status);
  }
}

ControlCycle::ControlCycle(const Robot& robot, CycleIK& ik, LoopSettings settings, PlantSettings gains)
    : robot_(robot), ik_(ik), settings_(settings), gains_(gains), fk_(robot, fk_settings(settings)),
      follower_(robot, ik, settings) {
  validate(settings_);
  validate(gains_);
  for (int j = 0; j < robot.num_joints(); ++j) {
    const ActuatorSettings& a = gains_.joint(robot, j);
    pid_[j].configure(a.kp, a.ki, a.kd, a.max_acceleration);
  }
  if (gains_.load.active()) load_ = std::make_unique<TipLoadModel>(robot, gains_.load, loaded_settings(settings_));
}

ControlCycle::~ControlCycle() = default;

void ControlCycle::set_trajectory(MasterTrajectory trajectory) {
  trajectory_ = std::move(trajectory);
  cursor_ = 0;
  trajectory_done_ = trajectory_.empty();
}

void ControlCycle::reset(const double* q) {
  const std::string problem = robot_.check_joints(q, robot_.num_joints(), true);
  if (!problem.empty()) throw std::invalid_argument(problem);
  follower_.reset(q);
  for (int j = 0; j < robot_.num_joints(); ++j) pid_[j].reset();
  fk_warm_ = false;
  cursor_ = 0;
  trajectory_done_ = trajectory_.empty();
  out_ = CycleOutputs();
  // The slave tip reported until a measurement gives one: the start joints'.
  for (int j = 0; j < robot_.num_joints(); ++j) last_q_[j] = q[j];
  const FKResult& tip = fk_.solve(q);
  const Vec3 p = tip.position(), t = tip.tangent();
  const bool ok = tip.converged && p.allFinite() && t.allFinite();
  for (int k = 0; k < 3; ++k) {
    last_p_[k] = ok ? p[k] : 0.0;
    last_t_[k] = ok ? t[k] : (k == 2 ? 1.0 : 0.0);
    out_.slave_p[k] = last_p_[k];
    out_.slave_t[k] = last_t_[k];
  }
}

const CycleOutputs& ControlCycle::step(const CycleInputs& in) noexcept {
  try {
    step_unguarded(in);
  } catch (...) {
    // Nothing in a step should throw; if something does, hold: no motion, no
    // force, and the exception flag (the thread stops on it).
    const int nj = robot_.num_joints();
    for (int j = 0; j < nj; ++j) {
      out_.actuator.q_desired[j] = follower_.q_desired()[j];
      out_.actuator.acceleration[j] = 0.0;
    }
    out_.actuator.hold = true;
    for (int k = 0; k < 3; ++k) out_.force[k] = out_.record.force[k] = 0.0;
    out_.safety |= kSafetyException;
    out_.actuator.safety = out_.safety;
    out_.record.safety = out_.safety;
  }
  return out_;
}

void ControlCycle::step_unguarded(const CycleInputs& in) {
  const int nj = robot_.num_joints();
  const double dt = 1.0 / settings_.rate_hz, t = in.time;
  Telemetry& rec = out_.record;
  rec = Telemetry();
  rec.time = t;
  out_.safety = kSafetyOk;
  std::uint32_t& safety = out_.safety;

  // 1. The master command: the scripted trajectory, else the mailbox's.
  double mp[3] = {0, 0, 0}, mt[3] = {0, 0, 1};
  bool have = false;
  double age = 0.0;
  if (!trajectory_done_) {
    if (trajectory_.sample(t, cursor_, mp, mt)) {
      have = true;
    } else {
      trajectory_done_ = true;
    }
  }
  if (!have && in.command.present) {
    copy3(in.command.p, mp);
    copy3(in.command.t, mt);
    have = true;
    age = t - in.command.time;
  }
  if (in.mailbox_busy && trajectory_done_) safety |= kSafetyMailboxBusy;
  copy3(mp, rec.master_p);
  copy3(mt, rec.master_t);

  // 2. Safety on the command.
  if (!have) {
    safety |= kSafetyStopped;
  } else if (!(age <= settings_.watchdog_s)) {  // also a NaN age
    safety |= kSafetyWatchdog;
  } else if (!plausible_command(mp, mt, settings_.max_command_distance)) {
    safety |= kSafetyBadCommand;
  }

  // 3. The plant, and the exact tip of its measured joints.
  const PlantState& ps = in.plant;
  rec.plant_age_s = ps.age_s;
  // Without a valid measurement (or its tip) the slave tip reported is the
  // last one known, flagged by the cause (plant_lost, not_finite, fk_not_converged).
  Vec3 sp(last_p_[0], last_p_[1], last_p_[2]), st(last_t_[0], last_t_[1], last_t_[2]);
  Vec3 tip_force = Vec3::Zero();
  for (int j = 0; j < nj; ++j) rec.q_measured[j] = last_q_[j];
  bool tip_ok = false;
  if (!ps.valid) {
    safety |= kSafetyPlantLost;
  } else if (!all_finite(ps.q, nj) || !all_finite(ps.v, nj)) {
    safety |= kSafetyNotFinite;
  } else {
    for (int j = 0; j < nj; ++j) rec.q_measured[j] = last_q_[j] = ps.q[j];
    if (load_) {
      const TipLoadModel::Result& r = load_->solve(ps.q, fk_warm_);
      if (!r.converged) {
        safety |= kSafetyLoadNotConverged;
        fk_warm_ = false;
      } else if (!r.tip->tip.p.allFinite() || !r.tip->tip.R.allFinite() || !r.force.allFinite()) {
        safety |= kSafetyNotFinite;
        fk_warm_ = false;
      } else {
        sp = r.tip->position();
        st = r.tip->tangent();
        for (int k = 0; k < 3; ++k) {
          last_p_[k] = sp[k];
          last_t_[k] = st[k];
        }
        tip_force = r.force;
        tip_ok = true;
        fk_warm_ = true;
        // As without a load (below): the loaded equilibrium past a conjugate point
        // snaps; hold, tip reported, no force fed back.
        if (!(r.stability > 0.0)) safety |= kSafetyUnstable;
      }
    } else if (const FKResult& tip = fk_warm_ ? fk_.solve_warm(ps.q) : fk_.solve(ps.q); !tip.converged) {
      safety |= kSafetyFkNotConverged;
      fk_warm_ = false;  // the next solve starts cold, not from a failed iterate
    } else if (!tip.tip.p.allFinite() || !tip.tip.R.allFinite()) {
      safety |= kSafetyNotFinite;
      fk_warm_ = false;
    } else {
      sp = tip.position();
      st = tip.tangent();
      for (int k = 0; k < 3; ++k) {
        last_p_[k] = sp[k];
        last_t_[k] = st[k];
      }
      tip_ok = true;
      fk_warm_ = true;  // stay on the measured branch, unstable or not: it is the robot's
      // A converged solution past a conjugate point (stability.hpp): the robot's
      // equilibrium is unstable and it snaps under any disturbance. Hold; the tip is
      // still reported (it is a solution of the model), the force is zero.
      if (!(tip.stability > 0.0)) safety |= kSafetyUnstable;
    }
  }

  // 4. Follow: rate limits, then the IK; a failed or unreachable IK holds.
  if ((safety & kHoldsBeforeIk) == 0) {
    const IKBudget budget{settings_.ik_max_iterations, settings_.ik_budget_us};
    const IKResult* res = nullptr;
    safety |= follower_.follow(mp, mt, budget, res);
    rec.ik_us = res->microseconds;
    rec.ik_iterations = res->iterations;
    rec.ik_status = static_cast<int>(res->status);
  }
  const double* q_des = follower_.q_desired();
  copy3(follower_.target_position(), rec.target_p);
  copy3(follower_.target_tangent(), rec.target_t);

  // 5. Joint PIDs toward the desired joints (on the measured ones).
  ActuatorCommand& act = out_.actuator;
  const bool measured = ps.valid && all_finite(ps.q, nj) && all_finite(ps.v, nj);
  for (int j = 0; j < nj; ++j) {
    act.q_desired[j] = q_des[j];
    act.acceleration[j] = measured ? pid_[j].update(q_des[j] - ps.q[j], ps.v[j], dt) : 0.0;
    rec.q_desired[j] = q_des[j];
  }

  // 6. Force feedback, only while following (any hold: zero).
  Vec3 force = Vec3::Zero();
  if (tip_ok && (safety & ~kSafetyRateLimited) == 0) {
    if (!loop_feedback_force(gains_.load.feedback, sp, Vec3(mp[0], mp[1], mp[2]), settings_.force_gain, tip_force,
                             gains_.load.feedback_scale, settings_.force_limit, force))
      safety |= kSafetyNotFinite;
  }
  if (!all_finite(act.acceleration, nj)) {  // belt and braces: nothing non-finite leaves the loop
    for (int j = 0; j < nj; ++j) act.acceleration[j] = 0.0;
    safety |= kSafetyNotFinite;
  }
  for (int k = 0; k < 3; ++k) {
    out_.force[k] = rec.force[k] = force[k];
    out_.slave_p[k] = rec.slave_p[k] = sp[k];
    out_.slave_t[k] = rec.slave_t[k] = st[k];
    rec.tip_force[k] = tip_force[k];
  }
  act.hold = (safety & ~kSafetyRateLimited) != 0;
  act.safety = safety;
  rec.safety = safety;
  out_.trajectory_done = trajectory_done_;
}

}  // namespace ctrkit
