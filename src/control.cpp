#include "ctrkit/control.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace ctrkit {
namespace {

long long now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<long long>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void sleep_until_ns(long long t) {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(t / 1000000000LL);
  ts.tv_nsec = static_cast<long>(t % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

bool finite_vec(const double* v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

// Minimum-jerk blend s(u) = 10u^3 - 15u^4 + 6u^5 for u in [0, 1].
double min_jerk(double u) {
  u = std::min(std::max(u, 0.0), 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

}  // namespace

// --- PID and plant ------------------------------------------------------------

void JointPid::configure(double kp, double ki, double kd, double limit) {
  kp_ = kp;
  ki_ = ki;
  kd_ = kd;
  limit_ = limit;
  integral_ = 0.0;
}

double JointPid::update(double error, double velocity, double dt) {
  // Derivative on the measured velocity (no kick when the target jumps).
  const double unsat = kp_ * error + ki_ * integral_ - kd_ * velocity;
  const double out = std::min(std::max(unsat, -limit_), limit_);
  // Anti-windup: integrate only while not saturated, or while the error unwinds it.
  if (out == unsat || (unsat > out) != (error > 0)) integral_ += error * dt;
  return out;
}

SimulatedRobot::SimulatedRobot(const Robot& robot, PlantSettings settings)
    : robot_(&robot), settings_(settings) {
  const int n = robot.num_tubes(), nj = robot.num_joints();
  for (int j = 0; j < nj; ++j) {
    if (j < n) {
      lo_[j] = robot.description().rotations[static_cast<size_t>(j)].lower;
      hi_[j] = robot.description().rotations[static_cast<size_t>(j)].upper;
    } else {
      lo_[j] = robot.description().translations[static_cast<size_t>(j - n)].lower;
      hi_[j] = robot.description().translations[static_cast<size_t>(j - n)].upper;
    }
  }
}

const ActuatorSettings& SimulatedRobot::actuator(int j) const {
  return j < robot_->num_tubes() ? settings_.rotation : settings_.translation;
}

void SimulatedRobot::reset(const double* q) {
  for (int j = 0; j < robot_->num_joints(); ++j) {
    x_[j] = std::min(std::max(q[j], lo_[j]), hi_[j]);
    v_[j] = 0.0;
  }
}

void SimulatedRobot::step(const double* accel, double dt) {
  for (int j = 0; j < robot_->num_joints(); ++j) {
    const ActuatorSettings& a = actuator(j);
    double acc = std::min(std::max(accel[j], -a.max_acceleration), a.max_acceleration);
    acc -= a.viscous * v_[j];
    if (std::fabs(v_[j]) > 1e-9) acc -= a.coulomb * (v_[j] > 0 ? 1.0 : -1.0);
    v_[j] = std::min(std::max(v_[j] + acc * dt, -a.max_velocity), a.max_velocity);
    x_[j] += v_[j] * dt;
    if (x_[j] < lo_[j] || x_[j] > hi_[j]) {  // hard stop
      x_[j] = std::min(std::max(x_[j], lo_[j]), hi_[j]);
      v_[j] = 0.0;
    }
  }
}

void SimulatedRobot::measured(double* q) const {
  for (int j = 0; j < robot_->num_joints(); ++j) {
    const double r = actuator(j).encoder_resolution;
    q[j] = r > 0 ? std::round(x_[j] / r) * r : x_[j];
  }
}

// --- telemetry ring -------------------------------------------------------------

TelemetryRing::TelemetryRing(std::size_t capacity) {
  std::size_t c = 1;
  while (c < capacity) c <<= 1;
  buf_.resize(c);
  mask_ = c - 1;
}

bool TelemetryRing::push(const Telemetry& t) {
  const std::uint64_t head = head_.load(std::memory_order_relaxed);
  if (head - tail_.load(std::memory_order_acquire) > mask_) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  buf_[head & mask_] = t;
  head_.store(head + 1, std::memory_order_release);
  return true;
}

std::size_t TelemetryRing::pop(Telemetry* out, std::size_t max) {
  const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
  const std::uint64_t head = head_.load(std::memory_order_acquire);
  const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(head - tail, max));
  for (std::size_t k = 0; k < n; ++k) out[k] = buf_[(tail + k) & mask_];
  tail_.store(tail + n, std::memory_order_release);
  return n;
}

// --- master trajectory ----------------------------------------------------------

bool MasterTrajectory::sample(double t, double* p, double* tan) const {
  if (times.empty()) {
    if (!(amplitude > 0.0) || t > duration) return false;
    const double s = amplitude * std::sin(2.0 * M_PI * frequency * t);
    for (int k = 0; k < 3; ++k) {
      p[k] = center[k] + s * direction[k];
      tan[k] = tangent[k];
    }
    return true;
  }
  if (t > times.back()) return false;
  size_t k = 0;
  while (k + 1 < times.size() && t > times[k + 1]) ++k;
  if (k + 1 >= times.size() || t <= times[0]) {
    const size_t i = t <= times[0] ? 0 : times.size() - 1;
    for (int c = 0; c < 3; ++c) {
      p[c] = positions[3 * i + c];
      tan[c] = tangents[3 * i + c];
    }
    return true;
  }
  const double u = (t - times[k]) / (times[k + 1] - times[k]);
  const double s = linear ? std::min(std::max(u, 0.0), 1.0) : min_jerk(u);
  const Vec3 a = Eigen::Map<const Vec3>(&tangents[3 * k]), b = Eigen::Map<const Vec3>(&tangents[3 * k + 3]);
  // Tangent: slerp along the great circle, with the same blend.
  const double angle = std::atan2(a.cross(b).norm(), a.dot(b));
  Vec3 t_now = a;
  if (angle > 1e-9) {
    const Vec3 axis = a.cross(b).normalized();
    t_now = Eigen::AngleAxisd(s * angle, axis) * a;
  }
  for (int c = 0; c < 3; ++c) {
    p[c] = positions[3 * k + c] + s * (positions[3 * k + 3 + c] - positions[3 * k + c]);
    tan[c] = t_now[c];
  }
  return true;
}

// --- the loop -------------------------------------------------------------------

ControlLoop::ControlLoop(const TipModel& model, const Robot& robot, LoopSettings settings,
                         PlantSettings plant)
    : model_(model),
      robot_(robot),
      settings_(settings),
      ik_(model, [&] {
        IKSettings s;
        s.max_iterations = settings.ik_max_iterations;
        s.max_microseconds = settings.ik_budget_us;
        return s;
      }()),
      fk_(robot),
      plant_(robot, plant) {
  if (!(settings_.rate_hz >= 10.0 && settings_.rate_hz <= 20000.0))
    throw std::invalid_argument("loop rate must be in [10, 20000] Hz");
  if (!(settings_.watchdog_s > 0.0)) throw std::invalid_argument("watchdog must be > 0 s");
  for (int j = 0; j < robot.num_joints(); ++j) {
    const ActuatorSettings& a = plant_.actuator(j);
    pid_[j].configure(a.kp, a.ki, a.kd, a.max_acceleration);
  }
}

ControlLoop::~ControlLoop() { stop(); }

double ControlLoop::time() const { return (now_ns() - start_ns_) * 1e-9; }

void ControlLoop::set_trajectory(MasterTrajectory t) {
  if (running_.load()) throw std::logic_error("set_trajectory while the loop runs");
  trajectory_ = std::move(t);
  trajectory_done_.store(false);
}

void ControlLoop::command(const double* p, const double* t) {
  // One master driver writes at a time; the loop thread only reads.
  Command c;
  for (int k = 0; k < 3; ++k) {
    c.p[k] = p[k];
    c.t[k] = t[k];
  }
  c.time = start_ns_ ? time() : 0.0;
  command_.store(c);
}

void ControlLoop::feedback(double* force, double* slave_position, std::uint32_t& safety) const {
  const Feedback f = feedback_.load();
  for (int k = 0; k < 3; ++k) {
    force[k] = f.force[k];
    slave_position[k] = f.slave[k];
  }
  safety = f.safety;
}

void ControlLoop::start(const double* q0) {
  if (running_.load()) throw std::logic_error("the loop is already running");
  const std::string problem = robot_.check_joints(q0, robot_.num_joints(), true);
  if (!problem.empty()) throw std::invalid_argument(problem);
  plant_.reset(q0);
  for (int j = 0; j < robot_.num_joints(); ++j) {
    q_des_[j] = q0[j];
    pid_[j].reset();
  }
  have_target_ = false;
  last_cmd_seen_ = -1.0;
  cycles_ = 0;
  misses_ = 0;
  ik_over_ = 0;
  stop_.store(false);
  ready_.store(false);
  start_ns_ = now_ns();
  command_.store(Command{{0, 0, 0}, {0, 0, 1}, -1e9});  // an old command: the watchdog holds until a new one
  trajectory_done_.store(trajectory_.times.empty() && !(trajectory_.amplitude > 0.0));
  running_.store(true);
  thread_ = std::thread([this] { run(); });
  // Return once the thread has its scheduling and memory settled and time 0 is set.
  while (!ready_.load()) std::this_thread::sleep_for(std::chrono::microseconds(100));
}

void ControlLoop::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  running_.store(false);
}

void ControlLoop::run() {
  if (settings_.request_realtime) {
    sched_param sp{};
    sp.sched_priority = std::max(1, sched_get_priority_max(SCHED_FIFO) - 10);
    realtime_ = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
    locked_ = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  }
  start_ns_ = now_ns();  // time 0 after the set-up, so the first cycles are not late
  ready_.store(true);
  const long long period = static_cast<long long>(1e9 / settings_.rate_hz);
  long long deadline = start_ns_ + period;
  while (!stop_.load(std::memory_order_relaxed)) {
    sleep_until_ns(deadline);
    const long long woke = now_ns();
    const double lateness = (woke - deadline) * 1e-3;
    try {
      cycle((deadline - start_ns_) * 1e-9, lateness);
    } catch (...) {  // nothing in a cycle should throw; if it does, stop holding still
      break;
    }
    deadline += period;
    const long long after = now_ns();
    if (after > deadline) {  // missed the next deadline: count it, skip to the next slot
      misses_.fetch_add(1, std::memory_order_relaxed);
      deadline += ((after - deadline) / period + 1) * period;
    }
  }
  if (locked_) munlockall();
}

void ControlLoop::cycle(double t, double lateness_us) {
  const auto t0 = std::chrono::steady_clock::now();
  const int nj = robot_.num_joints();
  const double dt = 1.0 / settings_.rate_hz;
  Telemetry rec;
  rec.cycle = cycles_.load(std::memory_order_relaxed);
  rec.time = t;
  rec.lateness_us = lateness_us;

  // 1. Master command: the scripted trajectory, else the mailbox.
  double mp[3], mt[3];
  double cmd_age = 1e9;
  if (!trajectory_done_.load(std::memory_order_relaxed)) {
    if (trajectory_.sample(t, mp, mt)) {
      cmd_age = 0.0;
    } else {
      trajectory_done_.store(true);
    }
  }
  if (cmd_age > 0.0) {
    bool written = false;
    const Command c = command_.load(&written);
    for (int k = 0; k < 3; ++k) {
      mp[k] = c.p[k];
      mt[k] = c.t[k];
    }
    cmd_age = written && c.time > -1e8 ? t - c.time : 1e9;
  }
  for (int k = 0; k < 3; ++k) {
    rec.master_p[k] = mp[k];
    rec.master_t[k] = mt[k];
  }

  // 2. Safety: stale, non-finite, jumping or unreachable commands never reach the actuators.
  std::uint32_t safety = kSafetyOk;
  bool follow = true;
  if (cmd_age > settings_.watchdog_s) {
    safety |= cmd_age > 1e8 ? kSafetyStopped : kSafetyWatchdog;
    follow = false;
  } else if (!finite_vec(mp) || !finite_vec(mt) || Vec3(mt[0], mt[1], mt[2]).norm() < 1e-9) {
    safety |= kSafetyNotFinite;
    follow = false;
  }
  if (follow) {
    Vec3 want(mp[0], mp[1], mp[2]), want_t = Vec3(mt[0], mt[1], mt[2]).normalized();
    if (have_target_) {
      const Vec3 cur(target_p_[0], target_p_[1], target_p_[2]), cur_t(target_t_[0], target_t_[1], target_t_[2]);
      const Vec3 step = want - cur;
      const double max_step = settings_.max_tip_speed * dt;
      if (step.norm() > max_step) {
        want = cur + step * (max_step / step.norm());
        safety |= kSafetyRateLimited;
      }
      const double ang = std::atan2(cur_t.cross(want_t).norm(), cur_t.dot(want_t));
      const double max_ang = settings_.max_tangent_rate * dt;
      if (ang > max_ang && ang > 1e-12) {
        want_t = Eigen::AngleAxisd(max_ang, cur_t.cross(want_t).normalized()) * cur_t;
        safety |= kSafetyRateLimited;
      }
    }
    const IKResult& res = ik_.solve(want, want_t, q_des_);
    rec.ik_us = res.microseconds;
    rec.ik_iterations = res.iterations;
    rec.ik_status = static_cast<int>(res.status);
    if (res.microseconds > settings_.ik_budget_us) ik_over_.fetch_add(1, std::memory_order_relaxed);
    if (res.status == IKStatus::kInvalid || res.position_error > settings_.workspace_tolerance) {
      safety |= kSafetyWorkspace;  // hold the last reachable target
    } else {
      for (int j = 0; j < nj; ++j) q_des_[j] = res.q[j];
      for (int k = 0; k < 3; ++k) {
        target_p_[k] = want[k];
        target_t_[k] = want_t[k];
      }
      have_target_ = true;
    }
  }
  rec.safety = safety;
  for (int k = 0; k < 3; ++k) {
    rec.target_p[k] = target_p_[k];
    rec.target_t[k] = target_t_[k];
  }

  // 3. Joint PID -> plant.
  double qm[kMaxJoints], accel[kMaxJoints];
  plant_.measured(qm);
  for (int j = 0; j < nj; ++j) accel[j] = pid_[j].update(q_des_[j] - qm[j], plant_.velocity()[j], dt);
  plant_.step(accel, dt);
  plant_.measured(qm);

  // 4. Slave tip from the measured joints, exact model; force feedback.
  const FKResult& tip = fk_.solve_warm(qm);
  const Vec3 sp = tip.position(), st = tip.tangent();
  Vec3 force = Vec3::Zero();
  if (safety == kSafetyOk || safety == kSafetyRateLimited) {
    force = settings_.force_gain * (sp - Vec3(mp[0], mp[1], mp[2]));
    if (force.norm() > settings_.force_limit) force *= settings_.force_limit / force.norm();
  }
  for (int j = 0; j < nj; ++j) {
    rec.q_desired[j] = q_des_[j];
    rec.q_measured[j] = qm[j];
  }
  for (int k = 0; k < 3; ++k) {
    rec.slave_p[k] = sp[k];
    rec.slave_t[k] = st[k];
    rec.force[k] = force[k];
  }
  Feedback fb;
  for (int k = 0; k < 3; ++k) {
    fb.force[k] = force[k];
    fb.slave[k] = sp[k];
  }
  fb.safety = safety;
  feedback_.store(fb);
  rec.cycle_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  ring_.push(rec);
  cycles_.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace ctrkit
