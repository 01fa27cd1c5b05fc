// The slave side of the teleoperator (paper Fig. 5) against a simulated robot:
// a real-time loop that each cycle reads the latest master command, solves the
// inverse kinematics on the real-time model, runs joint PID controllers on a
// simulated plant, computes the slave tip from the measured joints with the
// exact model, and the force feedback to the master. Telemetry goes into a
// lock-free ring buffer that another thread drains.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "ctrkit/forward_kinematics.hpp"
#include "ctrkit/inverse_kinematics.hpp"

namespace ctrkit {

/// Actuator and stage dynamics of one joint: a mass driven by its PID through
/// acceleration and velocity limits, with viscous and Coulomb friction, hard
/// stops at the joint limits and a quantized encoder.
struct ActuatorSettings {
  double max_velocity = 10.0;       ///< rad/s or m/s
  double max_acceleration = 200.0;  ///< rad/s^2 or m/s^2
  double viscous = 2.0;             ///< 1/s (acceleration per unit velocity)
  double coulomb = 0.05;            ///< rad/s^2 or m/s^2
  double encoder_resolution = 1e-4; ///< rad or m per count
  // PID on the position error, output an acceleration command.
  double kp = 1421.0;  ///< 1/s^2: natural frequency 2 pi 6 Hz
  double ki = 2000.0;  ///< 1/s^3
  double kd = 53.0;    ///< 1/s: damping ratio 0.7
};

struct PlantSettings {
  ActuatorSettings rotation;
  ActuatorSettings translation = {0.1, 4.0, 2.0, 0.001, 1e-6, 1421.0, 2000.0, 53.0};
};

/// A value shared between one writer thread and reader threads without locks
/// (a seqlock): readers retry while a write is in progress.
template <class T>
class SeqLocked {
 public:
  void store(const T& v) {
    const std::uint64_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_release);
    std::atomic_thread_fence(std::memory_order_release);
    value_ = v;
    std::atomic_thread_fence(std::memory_order_release);
    seq_.store(s + 2, std::memory_order_release);
  }
  /// The value, and whether it was ever written.
  T load(bool* written = nullptr) const {
    T v;
    std::uint64_t s1, s2;
    do {
      s1 = seq_.load(std::memory_order_acquire);
      v = value_;
      std::atomic_thread_fence(std::memory_order_acquire);
      s2 = seq_.load(std::memory_order_acquire);
    } while (s1 != s2 || (s1 & 1u));
    if (written != nullptr) *written = s1 != 0;
    return v;
  }

 private:
  std::atomic<std::uint64_t> seq_{0};
  T value_{};
};

/// One joint's PID controller with output saturation and integral anti-windup.
class JointPid {
 public:
  void configure(double kp, double ki, double kd, double limit);
  double update(double error, double velocity, double dt);
  void reset() { integral_ = 0.0; }

 private:
  double kp_ = 0, ki_ = 0, kd_ = 0, limit_ = 0, integral_ = 0;
};

/// The simulated robot: joint positions and velocities, stepped at the loop rate.
class SimulatedRobot {
 public:
  SimulatedRobot(const Robot& robot, PlantSettings settings);
  void reset(const double* q);
  /// Applies an acceleration command per joint for dt seconds.
  void step(const double* accel_command, double dt);
  const double* position() const { return x_; }
  const double* velocity() const { return v_; }
  /// Encoder readings (quantized positions).
  void measured(double* q) const;
  const ActuatorSettings& actuator(int j) const;

 private:
  const Robot* robot_;
  PlantSettings settings_;
  double x_[kMaxJoints] = {}, v_[kMaxJoints] = {}, lo_[kMaxJoints], hi_[kMaxJoints];
};

/// Why a cycle did not follow the master command as given.
enum SafetyFlag : std::uint32_t {
  kSafetyOk = 0,
  kSafetyWatchdog = 1u << 0,     ///< no fresh command: holding
  kSafetyNotFinite = 1u << 1,    ///< NaN or infinite command refused: holding
  kSafetyRateLimited = 1u << 2,  ///< the command jumped: approached at bounded speed
  kSafetyWorkspace = 1u << 3,    ///< out of the workspace: holding the last reachable target
  kSafetyStopped = 1u << 4,      ///< no command yet: holding
};

struct LoopSettings {
  double rate_hz = 1000.0;
  double watchdog_s = 0.05;
  double max_tip_speed = 0.2;       ///< m/s: commands jumping faster are approached at this speed
  double max_tangent_rate = 3.0;    ///< rad/s
  double workspace_tolerance = 2e-3;  ///< m: IK error above this counts as out of the workspace
  double force_gain = 200.0;        ///< N/m: force feedback = gain * (slave - master), saturated
  double force_limit = 3.0;         ///< N
  double ik_budget_us = 300.0;      ///< per cycle
  int ik_max_iterations = 8;
  bool request_realtime = true;     ///< ask for SCHED_FIFO and locked memory
};

/// One cycle's record.
struct Telemetry {
  std::uint64_t cycle = 0;
  double time = 0.0;          ///< s since start
  double lateness_us = 0.0;   ///< wake-up after the deadline
  double ik_us = 0.0;
  double cycle_us = 0.0;      ///< work time of the cycle
  std::int32_t ik_iterations = 0;
  std::int32_t ik_status = 0;
  std::uint32_t safety = 0;
  double master_p[3], master_t[3];   ///< the command received
  double target_p[3], target_t[3];   ///< what the IK was asked for after the safety checks
  double q_desired[kMaxJoints], q_measured[kMaxJoints];
  double slave_p[3], slave_t[3];     ///< exact tip of the measured joints
  double force[3];                   ///< to the master, N
};

/// Single-producer single-consumer ring of Telemetry records, lock-free.
class TelemetryRing {
 public:
  explicit TelemetryRing(std::size_t capacity_pow2 = 1u << 14);  // 16 s at 1 kHz
  bool push(const Telemetry& t);  ///< false (and counted) when full
  std::size_t pop(Telemetry* out, std::size_t max);
  std::uint64_t dropped() const { return dropped_.load(); }

 private:
  std::vector<Telemetry> buf_;
  std::size_t mask_;
  std::atomic<std::uint64_t> head_{0}, tail_{0}, dropped_{0};
};

/// A master trajectory evaluated inside the loop (the scripted operator):
/// waypoints joined by minimum-jerk segments, or a sinusoid about a centre.
struct MasterTrajectory {
  /// Between waypoints: a minimum-jerk blend (stops at each waypoint: for
  /// point-to-point moves), or linear (for densely recorded trajectories).
  bool linear = false;
  std::vector<double> times;      ///< s, increasing; waypoint k reached at times[k]
  std::vector<double> positions;  ///< 3 per waypoint
  std::vector<double> tangents;   ///< 3 per waypoint
  // Sinusoid (used when times is empty and amplitude > 0): centre + a sin(2 pi f t) dir.
  double center[3] = {}, tangent[3] = {0, 0, 1}, direction[3] = {1, 0, 0};
  double amplitude = 0.0, frequency = 0.0, duration = 0.0;
  /// Command at time t; false after the end.
  bool sample(double t, double* p, double* tan) const;
};

class ControlLoop {
 public:
  /// The loop keeps references to `model` and `robot`: they must outlive it.
  ControlLoop(const TipModel& model, const Robot& robot, LoopSettings settings = {},
              PlantSettings plant = {});
  ~ControlLoop();

  /// Starts the loop thread from joints q0 (the robot rests there).
  void start(const double* q0);
  /// Stops and joins; safe to call twice.
  void stop();
  bool running() const { return running_.load(); }

  /// The latest master command (any thread; the loop takes the newest).
  void command(const double* position, const double* tangent);
  /// Replaces the scripted trajectory (before start, or while stopped).
  void set_trajectory(MasterTrajectory t);
  bool trajectory_done() const { return trajectory_done_.load(); }

  TelemetryRing& telemetry() { return ring_; }
  /// The last cycle's force feedback (N), slave tip (m) and safety flags (any thread).
  void feedback(double* force, double* slave_position, std::uint32_t& safety) const;
  bool realtime_granted() const { return realtime_; }
  bool memory_locked() const { return locked_; }
  std::uint64_t cycles() const { return cycles_.load(); }
  std::uint64_t deadline_misses() const { return misses_.load(); }
  std::uint64_t ik_budget_exceeded() const { return ik_over_.load(); }
  double time() const;

 private:
  void run();
  void cycle(double t, double lateness_us);

  const TipModel& model_;
  const Robot& robot_;
  LoopSettings settings_;
  InverseKinematics ik_;
  ForwardKinematics fk_;
  SimulatedRobot plant_;
  JointPid pid_[kMaxJoints];
  TelemetryRing ring_;
  MasterTrajectory trajectory_;
  std::thread thread_;
  std::atomic<bool> running_{false}, stop_{false}, trajectory_done_{false}, ready_{false};
  std::atomic<std::uint64_t> cycles_{0}, misses_{0}, ik_over_{0};
  bool realtime_ = false, locked_ = false;
  // Mailboxes: the newest master command (any thread writes), the last feedback (the loop writes).
  struct Command {
    double p[3], t[3], time;
  };
  struct Feedback {
    double force[3], slave[3];
    std::uint32_t safety;
  };
  SeqLocked<Command> command_;
  SeqLocked<Feedback> feedback_;
  // Loop state (loop thread only).
  double q_des_[kMaxJoints] = {}, target_p_[3] = {}, target_t_[3] = {0, 0, 1};
  bool have_target_ = false;
  double last_cmd_seen_ = -1.0;
  std::uint64_t last_seq_ = 0;
  long long start_ns_ = 0;
};

}  // namespace ctrkit
