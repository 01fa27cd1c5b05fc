#include "ctrkit/control/realtime_thread.hpp"
#include "ctrkit/input_error.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace ctrkit::control {
namespace {

void sleep_until_ns(long long t) {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(t / 1000000000LL);
  ts.tv_nsec = static_cast<long>(t % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// Touches `bytes` of stack so that the first cycles take no page faults on it.
__attribute__((noinline)) void prefault_stack(std::size_t bytes) {
  constexpr std::size_t kChunk = 4096;
  volatile unsigned char page[kChunk];
  page[0] = 0;
  page[kChunk - 1] = page[0];
  if (bytes > kChunk) prefault_stack(bytes - kChunk);
}

}  // namespace

long long RealtimeThread::clock_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<long long>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

RealtimeThread::RealtimeThread(RealtimeSettings settings) : settings_(settings) {
  if (!(settings_.rate_hz >= 10.0 && settings_.rate_hz <= 20000.0))
    throw InputError("loop rate must be in [10, 20000] Hz");
}

RealtimeThread::~RealtimeThread() { stop(); }

long long RealtimeThread::time_ns() const { return settings_.clock ? settings_.clock->now_ns() : clock_ns(); }

void RealtimeThread::sleep_until(long long t) const {
  if (settings_.clock)
    settings_.clock->sleep_until_ns(t);
  else
    sleep_until_ns(t);
}

double RealtimeThread::now() const {
  const long long s = start_ns_.load(std::memory_order_acquire);
  return s == 0 ? 0.0 : (time_ns() - s) * 1e-9;
}

void RealtimeThread::start(Body body, void* context) {
  if (thread_.joinable()) {
    if (running()) throw std::logic_error("the loop is already running");
    thread_.join();  // it stopped by itself: collect it
  }
  stop_.store(false);
  ready_.store(false);
  failed_.store(false);
  misses_.store(0);
  running_.store(true, std::memory_order_release);
  thread_ = std::thread([this, body, context] { run(body, context); });
  while (!ready_.load(std::memory_order_acquire)) std::this_thread::sleep_for(std::chrono::microseconds(100));
}

void RealtimeThread::stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  running_.store(false, std::memory_order_release);
}

void RealtimeThread::run(Body body, void* context) {
  bool locked = false;
  if (settings_.request_realtime) {
    sched_param sp{};
    sp.sched_priority = std::max(1, sched_get_priority_max(SCHED_FIFO) - 10);
    realtime_.store(pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0, std::memory_order_release);
    locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    locked_.store(locked, std::memory_order_release);
  } else {
    realtime_.store(false, std::memory_order_release);
    locked_.store(false, std::memory_order_release);
  }
  prefault_stack(settings_.prefault_stack);
  const long long start = time_ns();  // time 0 after the set-up, so the first cycles are not late
  start_ns_.store(start, std::memory_order_release);
  ready_.store(true, std::memory_order_release);
  const long long period = static_cast<long long>(1e9 / settings_.rate_hz);
  long long deadline = start + period;
  Tick tick;
  try {
    while (!stop_.load(std::memory_order_acquire)) {
      sleep_until(deadline);
      tick.time = (deadline - start) * 1e-9;
      tick.lateness_us = (time_ns() - deadline) * 1e-3;
      if (!body(context, tick)) break;
      ++tick.index;
      deadline += period;
      const long long after = time_ns();
      if (after > deadline) {  // missed the next deadline: count it, skip to the next slot
        misses_.fetch_add(1, std::memory_order_relaxed);
        deadline += ((after - deadline) / period + 1) * period;
      }
    }
  } catch (...) {
    failed_.store(true, std::memory_order_release);
  }
  if (locked) munlockall();
  running_.store(false, std::memory_order_release);
}

}  // namespace ctrkit::control
