#include "ctrkit/control/cycle.hpp"
#include "ctrkit/input_error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "ctrkit/control/safety.hpp"
#include "ctrkit/small_matrix.hpp"
#include "../number_text.hpp"

namespace ctrkit::control {
namespace {

FKSettings fk_settings(const LoopSettings& s) {
  FKSettings f;
  f.max_iterations = s.fk_max_iterations;
  return f;
}

LoadedFKSettings loaded_settings(const LoopSettings& s) {
  LoadedFKSettings f;
  f.max_iterations = s.fk_max_iterations;
  return f;
}

}  // namespace

ControlCycle::ControlCycle(const Robot& robot, CycleIK& ik, LoopSettings settings, PlantSettings plant_settings)
    : robot_(robot), ik_(ik), settings_(settings), plant_settings_(plant_settings), fk_(robot, fk_settings(settings)),
      checks_(robot, settings, plant_settings), follower_(robot, ik, settings) {
  validate(settings_);
  validate(plant_settings_);
  for (int j = 0; j < robot.num_joints(); ++j) {
    const ActuatorSettings& a = plant_settings_.joint(robot, j);
    pid_[j].configure(a.kp, a.ki, a.kd, a.max_acceleration);
  }
  if (plant_settings_.load.active()) load_ = std::make_unique<TipLoadModel>(robot, plant_settings_.load, loaded_settings(settings_));
  const AnatomySettings& a = settings_.anatomy;
  if (a.anatomy != nullptr) {
    apply_anatomy(ik, settings_);  // the IK keeps the commanded joints clear
    ClearanceSettings cs;
    cs.sample_spacing = a.sample_spacing;
    cs.coarse_spacing = std::max(cs.coarse_spacing, a.sample_spacing);
    clearance_ = std::make_unique<BackboneClearance>(robot, a.anatomy, cs);
  }
}

ControlCycle::~ControlCycle() = default;

void ControlCycle::set_trajectory(MasterTrajectory trajectory) {
  trajectory_ = std::move(trajectory);
  cursor_ = 0;
  trajectory_done_ = trajectory_.empty();
}

void ControlCycle::reset(const double* q) {
  const std::string problem = robot_.check_joints(q, robot_.num_joints(), true);
  if (!problem.empty()) throw InputError(problem);
  follower_.reset(q);
  checks_.reset();
  for (int j = 0; j < robot_.num_joints(); ++j) pid_[j].reset();
  fk_warm_ = clear_fk_warm_ = false;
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
  rec.clearance = std::numeric_limits<double>::quiet_NaN();
  if (!ps.valid) {
    safety |= kSafetyPlantLost;
  } else if (!all_finite(ps.q, nj) || !all_finite(ps.v, nj)) {
    safety |= kSafetyNotFinite;
  } else if (const std::uint32_t lies = checks_.check(t, ps, follower_.q_desired()); lies != 0) {
    // A measurement the loop does not believe: its tip is not computed (the last
    // known one is reported), the robot holds.
    safety |= lies;
    for (int j = 0; j < nj; ++j) {
      rec.q_measured[j] = ps.q[j];
      rec.v_measured[j] = ps.v[j];
    }
  } else {
    for (int j = 0; j < nj; ++j) rec.v_measured[j] = ps.v[j];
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
  // The measured backbone's clearance: resolved up to the fixture range above the
  // margin (beyond it, the screening's bound suffices), on the unloaded model (the
  // load's tip came from the loaded one: its own unloaded solve, warm).
  if (clearance_ && tip_ok) {
    bool solved = !load_;
    if (load_) {
      solved = (clear_fk_warm_ ? fk_.solve_warm(ps.q) : fk_.solve(ps.q)).converged;
      clear_fk_warm_ = solved;
    }
    const AnatomySettings& a = settings_.anatomy;
    const ClearanceResult& c =
        solved ? clearance_->evaluate(fk_, ps.q, a.clearance + a.fixture_range) : clearance_->last();
    if (!solved || !c.valid) {
      safety |= kSafetyFkNotConverged;
    } else {
      rec.clearance = c.closest.clearance;
      if (!(c.closest.clearance >= a.clearance)) safety |= kSafetyClearance;
    }
  }

  // 4. Follow: rate limits, then the IK; a failed or unreachable IK holds.
  if ((safety & kSafetyHolds) == 0) {  // steps 1-3 raised no hold
    const IKResult* res = nullptr;
    safety |= follower_.follow(mp, mt, settings_.ik_budget, res);
    rec.ik_us = res->microseconds;
    rec.ik_iterations = res->iterations;
    rec.ik_status = static_cast<int>(res->status);
  }
  const double* q_des = follower_.q_desired();
  copy3(follower_.target_position(), rec.target_p);
  copy3(follower_.target_tangent(), rec.target_t);

  // 5. Joint PIDs toward the desired joints (on the measured ones).
  ActuatorCommand& act = out_.actuator;
  // No PID on a measurement that is not believed: zero acceleration (the driver brakes on the hold bit).
  const bool measured =
      ps.valid && all_finite(ps.q, nj) && all_finite(ps.v, nj) && (safety & kSafetyPlantFaults) == 0;
  for (int j = 0; j < nj; ++j) {
    act.q_desired[j] = q_des[j];
    act.acceleration[j] = measured ? pid_[j].update(q_des[j] - ps.q[j], ps.v[j], dt) : 0.0;
    rec.q_desired[j] = q_des[j];
  }

  // 6. Force feedback, only while following (any hold: zero).
  Vec3 force = Vec3::Zero(), wall = Vec3::Zero();
  if (tip_ok && (safety & kSafetyHolds) == 0) {
    const Vec3 master(mp[0], mp[1], mp[2]);
    if (!loop_feedback_force(plant_settings_.load.feedback, sp, master, settings_.force_gain, tip_force,
                             plant_settings_.load.feedback_scale, settings_.force_limit, force))
      safety |= kSafetyNotFinite;
    // The virtual fixture: the wall at the commanded backbone's closest point.
    const ClearancePoint* c = clearance_ ? ik_.answer_clearance() : nullptr;
    const AnatomySettings& a = settings_.anatomy;
    if (c != nullptr && !wall_force(sp, master, c->normal, c->clearance, a.clearance + a.command_margin,
                                    a.fixture_range, a.fixture_stiffness, settings_.force_limit, wall))
      safety |= kSafetyNotFinite;
    const Vec3 total = force + wall;
    const double n = total.norm();
    force = n > settings_.force_limit ? Vec3(total * (settings_.force_limit / n)) : total;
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
    rec.wall_force[k] = wall[k];
  }
  act.hold = (safety & kSafetyHolds) != 0;
  act.safety = safety;
  rec.safety = safety;
  out_.trajectory_done = trajectory_done_;
}

}  // namespace ctrkit::control
