// One record per loop cycle, and the single-producer single-consumer ring that
// carries them out of the loop thread without locks on the loop's side.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <vector>

#include "ctrkit/small_matrix.hpp"

namespace ctrkit::control {

/// One cycle's record.
struct Telemetry {
  std::uint64_t cycle = 0;
  double time = 0.0;          ///< s since start (the cycle's deadline)
  double lateness_us = 0.0;   ///< wake-up after the deadline
  double ik_us = 0.0;
  double cycle_us = 0.0;      ///< work time of the cycle
  double plant_age_s = 0.0;   ///< age of the plant's measurement
  std::int32_t ik_iterations = 0;
  std::int32_t ik_status = 0;
  std::uint32_t safety = 0;          ///< SafetyFlag bits (control/safety_flags.hpp)
  double master_p[3] = {}, master_t[3] = {};   ///< the command received
  double target_p[3] = {}, target_t[3] = {};   ///< what the IK was asked for after the safety checks
  double q_desired[kMaxJoints] = {}, q_measured[kMaxJoints] = {};
  double v_measured[kMaxJoints] = {};          ///< the plant's measured velocities (as reported)
  double slave_p[3] = {}, slave_t[3] = {};     ///< exact tip of the measured joints
  double force[3] = {};                        ///< to the master, N
  double tip_force[3] = {};                    ///< the plant's modelled load on the tip (constant + contact), N
  /// With an anatomy (LoopSettings::anatomy): the measured joints' clearance, m
  /// (NaN while no tip of them is known, or without an anatomy), and the virtual
  /// fixture's share of `force` (before the common saturation), N.
  double clearance = 0.0;
  double wall_force[3] = {};
};

/// Lock-free for its one producer; consumers take a mutex among themselves.
/// Writer: the loop thread only (the ring is private to ControlLoop, which
/// pushes from its thread alone). Readers: any thread, one at a time.
class TelemetryRing {
 public:
  explicit TelemetryRing(std::size_t capacity = 1u << 14);  // 16 s at 1 kHz; rounded up to a power of 2
  /// Producer. False (and counted) when full; never blocks, never allocates.
  bool push(const Telemetry& t) noexcept;
  /// Consumers: up to `max` oldest records into `out`.
  std::size_t pop(Telemetry* out, std::size_t max);
  std::uint64_t dropped() const noexcept { return idx_.dropped.load(std::memory_order_relaxed); }
  std::size_t capacity() const noexcept { return mask_ + 1; }

  /// The indices, each on its own cache line: the producer writes head and
  /// dropped, the consumer tail; sharing a line would bounce it between cores
  /// every cycle. (Public so that a test can check the layout.)
  static constexpr std::size_t kCacheLine = 64;
  struct Indices {
    std::atomic<std::uint64_t> head{0};
    char pad0[kCacheLine - sizeof(std::atomic<std::uint64_t>)];
    std::atomic<std::uint64_t> tail{0};
    char pad1[kCacheLine - sizeof(std::atomic<std::uint64_t>)];
    std::atomic<std::uint64_t> dropped{0};
    char pad2[kCacheLine - sizeof(std::atomic<std::uint64_t>)];
  };

 private:
  std::vector<Telemetry> buf_;
  std::size_t mask_;
  Indices idx_;
  std::mutex consumers_;
};

}  // namespace ctrkit::control
