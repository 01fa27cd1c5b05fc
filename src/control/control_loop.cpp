#include "ctrkit/control/control_loop.hpp"
#include "ctrkit/input_error.hpp"

#include <chrono>
#include <cstring>
#include <exception>
#include <stdexcept>

namespace ctrkit::control {
namespace {

RealtimeSettings realtime_settings(const LoopSettings& s) {
  RealtimeSettings r;
  r.rate_hz = s.rate_hz;
  r.request_realtime = s.request_realtime;
  return r;
}

const LoopSettings& validated(const LoopSettings& s) {
  validate(s);
  return s;
}

}  // namespace

ControlLoop::ControlLoop(const Robot& robot, CycleIK& ik, Plant& plant, LoopSettings settings,
                         PlantSettings plant_settings)
    : robot_(robot),
      ik_(ik),
      plant_(plant),
      settings_(validated(settings)),
      cycle_(robot, ik, settings, plant_settings),
      thread_(realtime_settings(settings)) {
  if (plant_.num_joints() != robot.num_joints())
    throw InputError("the plant has " + std::to_string(plant_.num_joints()) + " joints, the robot " +
                                std::to_string(robot.num_joints()));
}

ControlLoop::~ControlLoop() { stop(); }

void ControlLoop::set_trajectory(MasterTrajectory t) {
  if (running()) throw std::logic_error("set_trajectory while the loop runs");
  cycle_.set_trajectory(std::move(t));
  trajectory_done_.store(cycle_.trajectory().empty(), std::memory_order_release);
}

void ControlLoop::command(const double* p, const double* t) noexcept {
  StampedCommand c;
  for (int k = 0; k < 3; ++k) {
    c.p[k] = p[k];
    c.t[k] = t[k];
  }
  c.clock_ns = RealtimeThread::clock_ns();
  c.present = true;
  command_.store(c);
}

void ControlLoop::feedback(double* force, double* slave_position, std::uint32_t& safety) const {
  Feedback f{};
  if (feedback_.try_load(f, 64) != Mailbox<Feedback>::Read::kOk) {
    f = Feedback{};
    f.safety = fault() ? fault() : kSafetyStopped;
  }
  for (int k = 0; k < 3; ++k) {
    force[k] = f.force[k];
    slave_position[k] = f.slave[k];
  }
  safety = f.safety;
}

std::string ControlLoop::fault_message() const {
  if (running() || fault() == 0) return {};
  return std::string(fault_message_);
}

void ControlLoop::start(const double* q0, double plant_wait_s) {
  if (running()) throw std::logic_error("the loop is already running");
  thread_.stop();  // collect a thread that stopped by itself
  const std::string problem = robot_.check_joints(q0, robot_.num_joints(), true);
  if (!problem.empty()) throw InputError(problem);
  double q_now[kMaxJoints] = {};
  plant_.prepare(q0, plant_wait_s, q_now);
  // Start where the plant is (an external plant's driver decides), within the limits.
  const std::string where = robot_.check_joints(q_now, robot_.num_joints(), true);
  if (!where.empty()) throw std::runtime_error("the plant is outside the robot's limits: " + where);
  cycle_.reset(q_now);
  cycles_.store(0);
  ik_over_.store(0);
  busy_.store(0);
  fault_.store(0);
  fault_message_[0] = '\0';
  in_ = CycleInputs();
  trajectory_done_.store(cycle_.trajectory().empty(), std::memory_order_release);
  command_.store(StampedCommand{{0, 0, 0}, {0, 0, 1}, 0, false});  // no command yet: hold
  thread_.start(&ControlLoop::body, this);
}

void ControlLoop::stop() {
  thread_.stop();
  command_.store(StampedCommand{{0, 0, 0}, {0, 0, 1}, 0, false});
}

bool ControlLoop::body(void* self, const Tick& tick) { return static_cast<ControlLoop*>(self)->cycle(tick); }

void ControlLoop::fail(const char* what) noexcept {
  std::strncpy(fault_message_, what, sizeof fault_message_ - 1);
  fault_message_[sizeof fault_message_ - 1] = '\0';
  fault_.store(kSafetyException, std::memory_order_release);
  Feedback fb{};
  fb.safety = kSafetyException;
  feedback_.store(fb);
  try {  // a last hold command, if the plant still takes one
    ActuatorCommand hold;
    hold.hold = true;
    hold.safety = kSafetyException;
    plant_.write(0.0, 1.0 / settings_.rate_hz, hold);
  } catch (...) {
  }
}

bool ControlLoop::cycle(const Tick& tick) noexcept {
  try {
    const auto t0 = std::chrono::steady_clock::now();
    if (tick.index == 0) start_ns_ = thread_.start_ns();
    in_.time = tick.time;
    // The newest command; a mailbox that stays busy keeps the previous one (it ages: the watchdog holds).
    StampedCommand c;
    const auto r = command_.try_load(c);
    in_.mailbox_busy = r == Mailbox<StampedCommand>::Read::kBusy;
    if (in_.mailbox_busy) {
      busy_.fetch_add(1, std::memory_order_relaxed);
    } else if (r == Mailbox<StampedCommand>::Read::kOk) {
      in_.command.present = c.present;
      for (int k = 0; k < 3; ++k) {
        in_.command.p[k] = c.p[k];
        in_.command.t[k] = c.t[k];
      }
      in_.command.time = (c.clock_ns - start_ns_) * 1e-9;
    }
    plant_.read(tick.time, in_.plant);
    const CycleOutputs& out = cycle_.step(in_);
    plant_.write(tick.time, 1.0 / settings_.rate_hz, out.actuator);

    Feedback fb;
    for (int k = 0; k < 3; ++k) {
      fb.force[k] = out.force[k];
      fb.slave[k] = out.slave_p[k];
    }
    fb.safety = out.safety;
    feedback_.store(fb);
    if (out.record.ik_us > settings_.ik_budget.max_microseconds) ik_over_.fetch_add(1, std::memory_order_relaxed);
    if (out.trajectory_done) trajectory_done_.store(true, std::memory_order_release);
    Telemetry rec = out.record;
    rec.cycle = cycles_.load(std::memory_order_relaxed);
    rec.lateness_us = tick.lateness_us;
    rec.cycle_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    ring_.push(rec);
    cycles_.fetch_add(1, std::memory_order_relaxed);
    if (out.safety & kSafetyException) {
      fail("exception in the control cycle (caught in the step): holding, loop stopped");
      return false;
    }
    return true;
  } catch (const std::exception& e) {
    fail(e.what());
  } catch (...) {
    fail("unknown exception in the loop thread");
  }
  return false;
}

}  // namespace ctrkit::control
