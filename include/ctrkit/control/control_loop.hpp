// The slave side of the teleoperator (paper Fig. 5): the real-time thread runs
// the pure control cycle against a plant, fed by a command mailbox, and
// publishes feedback and telemetry.
//
// Who writes what (each enforced by access: the members are private and only
// the named code path touches them):
//   command mailbox    any thread, through command() (multi-writer safe)
//   feedback mailbox   the loop thread only (body of the real-time thread)
//   telemetry ring     pushed by the loop thread only; drained by any thread,
//                      one at a time (drain() serialises consumers)
//   trajectory, cycle  written only while stopped (set_trajectory() refuses
//                      otherwise); the cycle's state is the loop thread's
//   plant              read and written by the loop thread; prepared by start()
//   counters, fault    written by the loop thread, atomics
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "ctrkit/control/cycle.hpp"
#include "ctrkit/control/mailbox.hpp"
#include "ctrkit/control/realtime_thread.hpp"
#include "ctrkit/control/telemetry.hpp"

namespace ctrkit::control {

class ControlLoop {
 public:
  /// Drives `plant` with `ik` (ModelCycleIK on a fitted model, ExactCycleIK on
  /// the exact one; a SimulatedPlant or an ExternalPlant); `plant_settings` are
  /// the joint PIDs' gains and the tip load the exact model of the measured
  /// joints carries (a plant file's). Keeps references to `robot` (the robot as
  /// its file gives it), `ik` and `plant`: the caller owns them, and they must
  /// outlive the loop (as for ControlCycle: a controller keeps them beside it,
  /// nothing is allocated for them). Throws std::invalid_argument for bad
  /// settings or a plant of another joint count.
  ControlLoop(const Robot& robot, CycleIK& ik, Plant& plant, LoopSettings settings = {},
              PlantSettings plant_settings = {});
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// Prepares the plant (a simulated one starts at q0; an external one waits up
  /// to `plant_wait_s` for its driver and the loop starts where the driver
  /// is), then starts the loop thread. Throws std::invalid_argument for bad q0,
  /// std::runtime_error when the plant cannot be prepared.
  void start(const double* q0, double plant_wait_s = kDefaultPlantWait);
  /// Seconds start() waits for an external plant's driver by default.
  static constexpr double kDefaultPlantWait = 5.0;
  /// Stops and joins; safe to call twice.
  void stop();
  /// False once stopped, and also once the loop stopped itself on a fault
  /// (fault() says why).
  bool running() const { return thread_.running(); }

  /// The latest master command (any thread, any number of them; the loop takes the newest).
  void command(const double* position, const double* tangent) noexcept;
  /// Replaces the scripted trajectory (while stopped only: std::logic_error otherwise).
  void set_trajectory(MasterTrajectory t);
  bool trajectory_done() const { return trajectory_done_.load(std::memory_order_acquire); }

  /// Up to `max` telemetry records, oldest first (any thread; consumers take turns).
  std::size_t drain(Telemetry* out, std::size_t max) { return ring_.pop(out, max); }
  std::uint64_t telemetry_dropped() const { return ring_.dropped(); }
  /// The last cycle's force feedback (N), slave tip (m) and safety flags (any thread).
  void feedback(double* force, double* slave_position, std::uint32_t& safety) const;
  /// Flags of the fault that stopped the loop by itself (kSafetyException), else 0.
  std::uint32_t fault() const { return fault_.load(std::memory_order_acquire); }
  /// What that fault was (empty if none); complete once running() is false.
  std::string fault_message() const;

  bool realtime_granted() const { return thread_.realtime_granted(); }
  bool memory_locked() const { return thread_.memory_locked(); }
  std::uint64_t cycles() const { return cycles_.load(std::memory_order_relaxed); }
  std::uint64_t deadline_misses() const { return thread_.deadline_misses(); }
  std::uint64_t ik_budget_exceeded() const { return ik_over_.load(std::memory_order_relaxed); }
  /// Mailbox reads that gave up after the bounded retries.
  std::uint64_t mailbox_busy() const { return busy_.load(std::memory_order_relaxed); }
  /// Seconds since the loop's time 0.
  double time() const { return thread_.now(); }
  const Robot& robot() const { return robot_; }
  Plant& plant() { return plant_; }
  /// What the measurement checks tripped on (the loop thread's: read it while stopped).
  const PlantChecks& plant_checks() const { return cycle_.plant_checks(); }
  const char* ik_name() const { return ik_.name(); }

 private:
  static bool body(void* self, const Tick& tick);
  bool cycle(const Tick& tick) noexcept;
  void fail(const char* what) noexcept;

  // The mailbox's payload: stamped with the writer's monotonic clock, so that
  // writers never read the loop's time base.
  struct StampedCommand {
    double p[3], t[3];
    long long clock_ns;
    bool present;
  };
  struct Feedback {
    double force[3], slave[3];
    std::uint32_t safety;
  };

  const Robot& robot_;
  CycleIK& ik_;
  Plant& plant_;
  LoopSettings settings_;
  ControlCycle cycle_;
  TelemetryRing ring_;
  Mailbox<StampedCommand> command_;
  Mailbox<Feedback> feedback_;
  RealtimeThread thread_;
  std::atomic<bool> trajectory_done_{true};
  std::atomic<std::uint64_t> cycles_{0}, ik_over_{0}, busy_{0};
  std::atomic<std::uint32_t> fault_{0};
  char fault_message_[256] = {};  // written by the loop thread before it stops; read after
  // Loop thread only.
  CycleInputs in_;
  long long start_ns_ = 0;
};

}  // namespace ctrkit::control
