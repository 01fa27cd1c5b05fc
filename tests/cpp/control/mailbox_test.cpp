// The command mailbox: any number of writers, a reader that never blocks.
// Regression of issue 9 defect 1 (two writers left a one-writer seqlock's
// sequence odd and the loop's reader spun forever inside the cycle).
#include "ctrkit/control/mailbox.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

using namespace ctrkit;
using namespace ctrkit::control;

namespace {
struct Payload {  // every field equal to the same stamp unless a write was torn
  double a[7];
  long long stamp;
};
Payload make(long long stamp) {
  Payload p;
  for (double& v : p.a) v = static_cast<double>(stamp);
  p.stamp = stamp;
  return p;
}
bool whole(const Payload& p) {
  for (double v : p.a)
    if (v != static_cast<double>(p.stamp)) return false;
  return true;
}
}  // namespace

TEST(Mailbox, EmptyThenTheNewestValue) {
  Mailbox<Payload> m;
  Payload out = make(-1);
  EXPECT_EQ(m.try_load(out), Mailbox<Payload>::Read::kEmpty);
  m.store(make(3));
  m.store(make(4));
  ASSERT_EQ(m.try_load(out), Mailbox<Payload>::Read::kOk);
  EXPECT_EQ(out.stamp, 4);
  EXPECT_TRUE(whole(out));
  EXPECT_EQ(m.stores(), 2u);
}

// Two writers and a reader at full speed: every read is one whole write, every
// read returns (the reader is bounded), and after the writers stop the mailbox
// is readable again (the sequence is even). With the old one-writer seqlock
// this test hung in the reader.
TEST(Mailbox, TwoWritersNeverTearNorHangTheReader) {
  Mailbox<Payload> m;
  // Each writer stores at least kWrites values, and keeps storing until the
  // reader has read kReads times: on a loaded machine the reader may get no
  // time slice while the writers' first kWrites stores run, and a test that
  // then checks nothing would prove nothing. kMaxWrites bounds the test if the
  // reader were starved (then the reads check fails instead of hanging).
  constexpr long long kWrites = 200000, kReads = 20000, kMaxWrites = 100 * kWrites;
  std::atomic<bool> go{false};
  std::atomic<int> done{0};
  std::atomic<long long> reads{0}, written{0};
  auto writer = [&](long long base) {
    while (!go.load()) {
    }
    long long k = 1;
    for (; k <= kWrites || (reads.load(std::memory_order_relaxed) < kReads && k <= kMaxWrites); ++k) m.store(make(base + k));
    written.fetch_add(k - 1);
    done.fetch_add(1);
  };
  std::thread w1(writer, 0), w2(writer, 1000000000LL);
  long long busy = 0, torn = 0;
  go.store(true);
  while (done.load() < 2) {
    Payload p;
    const auto r = m.try_load(p, 4);
    if (r == Mailbox<Payload>::Read::kOk) {
      reads.fetch_add(1, std::memory_order_relaxed);
      if (!whole(p)) ++torn;
    } else if (r == Mailbox<Payload>::Read::kBusy) {
      ++busy;
    }
  }
  w1.join();
  w2.join();
  Payload last;
  ASSERT_EQ(m.try_load(last, 1), Mailbox<Payload>::Read::kOk);  // even sequence: nobody left it odd
  EXPECT_TRUE(whole(last));
  EXPECT_TRUE((last.stamp >= kWrites && last.stamp < 1000000000LL) || last.stamp >= 1000000000LL + kWrites);
  EXPECT_EQ(m.stores(), static_cast<std::uint64_t>(written.load()));
  EXPECT_EQ(torn, 0);
  EXPECT_GE(reads.load(), kReads);
  std::printf("reads %lld, busy %lld (bounded retries gave up), torn %lld\n", reads.load(), busy, torn);
}
