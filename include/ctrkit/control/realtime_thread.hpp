// The real-time thread: SCHED_FIFO and locked, prefaulted memory when the
// system grants them, and a body run on absolute deadlines (clock_nanosleep
// with TIMER_ABSTIME) so lateness never accumulates. A missed deadline is
// counted and the schedule skips to the next free slot.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>

namespace ctrkit::control {

/// The thread's time source. The default is CLOCK_MONOTONIC and clock_nanosleep;
/// tests pass a fake one so that deadlines, lateness and misses are deterministic.
class LoopClock {
 public:
  virtual ~LoopClock() = default;
  virtual long long now_ns() = 0;                ///< monotonic time, ns
  virtual void sleep_until_ns(long long t) = 0;  ///< returns at (or after) time t
};

struct RealtimeSettings {
  double rate_hz = 1000.0;
  bool request_realtime = true;     ///< ask for SCHED_FIFO (priority max - 10) and mlockall
  std::size_t prefault_stack = 256 * 1024;  ///< bytes of stack touched before the first cycle
  LoopClock* clock = nullptr;       ///< nullptr: CLOCK_MONOTONIC; else it must outlive the thread
};

/// What the body gets each cycle.
struct Tick {
  std::uint64_t index = 0;
  double time = 0.0;         ///< the deadline, s since the start
  double lateness_us = 0.0;  ///< wake-up after the deadline
};

class RealtimeThread {
 public:
  /// The body: called once per cycle on the thread; returns false to stop.
  /// It must not throw (an escaping exception stops the thread, see failed()).
  using Body = bool (*)(void* context, const Tick& tick);

  explicit RealtimeThread(RealtimeSettings settings);
  ~RealtimeThread();
  RealtimeThread(const RealtimeThread&) = delete;
  RealtimeThread& operator=(const RealtimeThread&) = delete;

  /// Starts the thread; returns once it has its scheduling and memory settled
  /// and time 0 is set.
  void start(Body body, void* context);
  /// Asks the thread to stop and joins it; safe to call twice.
  void stop();
  /// True from start() until the body returns false, stop() or an exception.
  bool running() const { return running_.load(std::memory_order_acquire); }
  bool failed() const { return failed_.load(std::memory_order_acquire); }
  bool realtime_granted() const { return realtime_.load(std::memory_order_acquire); }
  bool memory_locked() const { return locked_.load(std::memory_order_acquire); }
  std::uint64_t deadline_misses() const { return misses_.load(std::memory_order_relaxed); }
  /// Seconds since time 0 of the current (or last) run; 0 before the first.
  double now() const;
  /// The settings' clock at time 0 of the current (or last) run, ns (CLOCK_MONOTONIC
  /// by default); 0 before the first.
  long long start_ns() const { return start_ns_.load(std::memory_order_acquire); }
  /// CLOCK_MONOTONIC in ns.
  static long long clock_ns();

 private:
  void run(Body body, void* context);
  long long time_ns() const;
  void sleep_until(long long t) const;
  RealtimeSettings settings_;
  std::thread thread_;
  // Written by the thread, read by any: atomics.
  std::atomic<bool> running_{false}, stop_{false}, ready_{false}, failed_{false}, realtime_{false},
      locked_{false};
  std::atomic<std::uint64_t> misses_{0};
  std::atomic<long long> start_ns_{0};
};

}  // namespace ctrkit::control
