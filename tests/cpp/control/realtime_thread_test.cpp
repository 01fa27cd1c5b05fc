// The real-time thread (control/realtime_thread.hpp) on a fake clock: deadlines
// on an absolute grid, lateness as measured by the clock, a missed deadline
// counted once and the schedule moved to the next free slot, the body's stop,
// an escaping exception, restarts and the settings' checks. The fake clock
// makes every figure exact: nothing here depends on how loaded the machine is.
#include "ctrkit/control/realtime_thread.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

using namespace ctrkit;
using namespace ctrkit::control;

namespace {

constexpr long long kStart = 5'000'000'000LL;  // the fake clock's time at start(), ns
constexpr long long kPeriod = 1'000'000LL;     // 1 kHz

// Time moves only when the thread sleeps (to the deadline, plus `overshoot_ns`
// as a late wake-up would) or when the body says it worked (`work`).
class FakeClock final : public LoopClock {
 public:
  long long now_ns() override { return t.load(); }
  void sleep_until_ns(long long until) override {
    if (until > t.load()) t.store(until + overshoot_ns);
  }
  void work(long long ns) { t.fetch_add(ns); }
  std::atomic<long long> t{kStart};
  long long overshoot_ns = 0;
};

struct Recorder {
  FakeClock* clock = nullptr;
  int stop_after = 10;
  std::vector<Tick> ticks;
  std::vector<long long> work_ns;  // per tick: how long the body "runs"
  bool throw_at_3 = false;
};

bool record(void* context, const Tick& tick) {
  auto* r = static_cast<Recorder*>(context);
  r->ticks.push_back(tick);
  if (r->throw_at_3 && tick.index == 3) throw std::runtime_error("body failed");
  if (tick.index < r->work_ns.size()) r->clock->work(r->work_ns[tick.index]);
  return static_cast<int>(r->ticks.size()) < r->stop_after;
}

RealtimeSettings fake(FakeClock& clock) {
  RealtimeSettings s;
  s.request_realtime = false;
  s.clock = &clock;
  return s;
}

// The body stopped the thread by itself; running() turns false (no time limit:
// the thread has nothing left to do but return).
void wait_until_stopped(const RealtimeThread& t) {
  while (t.running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

}  // namespace

TEST(RealtimeThread, TicksOnAnAbsoluteGridFromTimeZero) {
  FakeClock clock;
  RealtimeThread thread(fake(clock));
  EXPECT_EQ(thread.now(), 0.0);  // before the first run
  Recorder rec{&clock, 100};
  thread.start(record, &rec);
  EXPECT_EQ(thread.start_ns(), kStart);
  wait_until_stopped(thread);
  thread.stop();
  ASSERT_EQ(rec.ticks.size(), 100u);
  for (std::size_t k = 0; k < rec.ticks.size(); ++k) {
    EXPECT_EQ(rec.ticks[k].index, k);
    EXPECT_DOUBLE_EQ(rec.ticks[k].time, (k + 1) * 1e-3);  // the first deadline is one period after time 0
    EXPECT_EQ(rec.ticks[k].lateness_us, 0.0);
  }
  EXPECT_EQ(thread.deadline_misses(), 0u);
  EXPECT_FALSE(thread.failed());
  EXPECT_FALSE(thread.realtime_granted());  // not requested
  EXPECT_FALSE(thread.memory_locked());
  EXPECT_DOUBLE_EQ(thread.now(), (clock.t.load() - kStart) * 1e-9);
}

TEST(RealtimeThread, LatenessIsTheWakeUpAfterTheDeadlineAndDoesNotAccumulate) {
  FakeClock clock;
  clock.overshoot_ns = 30'000;  // every wake-up 30 us late
  RealtimeThread thread(fake(clock));
  Recorder rec{&clock, 50};
  rec.work_ns.assign(50, 200'000);  // and 0.2 ms of work per cycle
  thread.start(record, &rec);
  wait_until_stopped(thread);
  thread.stop();
  ASSERT_EQ(rec.ticks.size(), 50u);
  for (std::size_t k = 0; k < rec.ticks.size(); ++k) {
    EXPECT_DOUBLE_EQ(rec.ticks[k].time, (k + 1) * 1e-3) << k;  // absolute deadlines: no drift
    EXPECT_DOUBLE_EQ(rec.ticks[k].lateness_us, 30.0) << k;
  }
  EXPECT_EQ(thread.deadline_misses(), 0u);
}

TEST(RealtimeThread, AMissedDeadlineIsCountedOnceAndTheScheduleSkipsToTheNextFreeSlot) {
  FakeClock clock;
  RealtimeThread thread(fake(clock));
  Recorder rec{&clock, 14};
  rec.work_ns.assign(14, 0);
  rec.work_ns[10] = 5 * kPeriod / 2;  // cycle 10 (deadline 11 ms) runs 2.5 periods: until 13.5 ms
  rec.work_ns[12] = kPeriod - 1;      // cycle 12 just fits
  thread.start(record, &rec);
  wait_until_stopped(thread);
  thread.stop();
  ASSERT_EQ(rec.ticks.size(), 14u);
  EXPECT_DOUBLE_EQ(rec.ticks[10].time, 11e-3);
  // 12 and 13 ms were missed; the next cycle waits for 14 ms, on the grid.
  EXPECT_DOUBLE_EQ(rec.ticks[11].time, 14e-3);
  EXPECT_EQ(rec.ticks[11].lateness_us, 0.0);
  EXPECT_DOUBLE_EQ(rec.ticks[12].time, 15e-3);
  EXPECT_DOUBLE_EQ(rec.ticks[13].time, 16e-3);
  EXPECT_EQ(thread.deadline_misses(), 1u);
}

TEST(RealtimeThread, AnEscapingExceptionStopsTheThreadAndIsFlagged) {
  FakeClock clock;
  RealtimeThread thread(fake(clock));
  Recorder rec{&clock, 1000};
  rec.throw_at_3 = true;
  thread.start(record, &rec);
  wait_until_stopped(thread);
  EXPECT_TRUE(thread.failed());
  EXPECT_EQ(rec.ticks.size(), 4u);
  thread.stop();
  thread.stop();  // twice is safe
  // A restart clears the flag and starts a new time 0.
  rec = Recorder{&clock, 5};
  const long long second_start = clock.t.load();
  thread.start(record, &rec);
  EXPECT_EQ(thread.start_ns(), second_start);
  wait_until_stopped(thread);
  thread.stop();
  EXPECT_FALSE(thread.failed());
  ASSERT_EQ(rec.ticks.size(), 5u);
  EXPECT_DOUBLE_EQ(rec.ticks[0].time, 1e-3);
}

namespace {
bool forever(void* context, const Tick&) {
  auto* clock = static_cast<FakeClock*>(context);
  clock->work(1);
  std::this_thread::yield();
  return true;
}
}  // namespace

TEST(RealtimeThread, StopJoinsARunningThreadAndStartRefusesASecondRun) {
  FakeClock clock;
  RealtimeThread thread(fake(clock));
  thread.start(forever, &clock);
  EXPECT_TRUE(thread.running());
  EXPECT_THROW(thread.start(forever, &clock), std::logic_error);
  thread.stop();
  EXPECT_FALSE(thread.running());
  EXPECT_FALSE(thread.failed());
}

TEST(RealtimeThread, RefusesRatesOutsideItsRange) {
  RealtimeSettings s;
  for (double rate : {5.0, 0.0, -1000.0, 30000.0, std::numeric_limits<double>::quiet_NaN(),
                      std::numeric_limits<double>::infinity()}) {
    s.rate_hz = rate;
    EXPECT_THROW(RealtimeThread t(s), std::invalid_argument) << rate;
  }
  s.rate_hz = 500.0;
  EXPECT_NO_THROW(RealtimeThread t(s));
}

// The default clock: a few real cycles (a smoke test; no timing is asserted).
TEST(RealtimeThread, RunsOnTheMonotonicClock) {
  RealtimeSettings s;
  s.request_realtime = false;
  RealtimeThread thread(s);
  Recorder rec{nullptr, 20};
  thread.start(record, &rec);
  EXPECT_GT(thread.start_ns(), 0);
  wait_until_stopped(thread);
  thread.stop();
  ASSERT_EQ(rec.ticks.size(), 20u);
  for (std::size_t k = 1; k < rec.ticks.size(); ++k) EXPECT_GT(rec.ticks[k].time, rec.ticks[k - 1].time);
}
