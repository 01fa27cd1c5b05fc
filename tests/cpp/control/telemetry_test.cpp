#include "ctrkit/control/telemetry.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

using namespace ctrkit;
using namespace ctrkit::control;

// Regression of issue 9 defect 7: head, tail and the drop counter shared a
// cache line. Each now has its own.
TEST(TelemetryRing, IndicesOnSeparateCacheLines) {
  using I = TelemetryRing::Indices;
  EXPECT_GE(offsetof(I, tail) - offsetof(I, head), TelemetryRing::kCacheLine);
  EXPECT_GE(offsetof(I, dropped) - offsetof(I, tail), TelemetryRing::kCacheLine);
  EXPECT_GE(sizeof(I) - offsetof(I, dropped), TelemetryRing::kCacheLine);
}

TEST(TelemetryRing, KeepsOrderAndCountsDropsWhenFull) {
  TelemetryRing ring(5);  // rounded up to 8
  EXPECT_EQ(ring.capacity(), 8u);
  Telemetry t;
  for (int k = 0; k < 10; ++k) {
    t.cycle = static_cast<std::uint64_t>(k);
    EXPECT_EQ(ring.push(t), k < 8);
  }
  EXPECT_EQ(ring.dropped(), 2u);
  Telemetry out[16];
  ASSERT_EQ(ring.pop(out, 3), 3u);
  EXPECT_EQ(out[0].cycle, 0u);
  EXPECT_EQ(out[2].cycle, 2u);
  ASSERT_EQ(ring.pop(out, 16), 5u);
  EXPECT_EQ(out[4].cycle, 7u);
  EXPECT_EQ(ring.pop(out, 16), 0u);
}

// One producer, two consumers draining concurrently (they take turns): every
// record arrives exactly once. A ThreadSanitizer target.
TEST(TelemetryRing, ProducerAndTwoConsumersLoseNothing) {
  TelemetryRing ring(1u << 10);
  constexpr std::uint64_t kRecords = 200000;
  std::vector<char> seen(kRecords, 0);
  std::atomic<std::uint64_t> got{0};
  auto consume = [&] {
    Telemetry buf[64];
    while (got.load() < kRecords) {
      const std::size_t n = ring.pop(buf, 64);
      for (std::size_t k = 0; k < n; ++k) {
        ++seen[buf[k].cycle];
        ASSERT_EQ(buf[k].time, static_cast<double>(buf[k].cycle));
      }
      got.fetch_add(n);
      if (n == 0) std::this_thread::yield();
    }
  };
  std::thread c1(consume), c2(consume);
  Telemetry t;
  for (std::uint64_t k = 0; k < kRecords; ++k) {
    t.cycle = k;
    t.time = static_cast<double>(k);
    while (!ring.push(t)) std::this_thread::yield();  // the test retries; the loop would count a drop
  }
  c1.join();
  c2.join();
  EXPECT_EQ(got.load(), kRecords);
  for (std::uint64_t k = 0; k < kRecords; ++k) ASSERT_EQ(seen[k], 1) << "record " << k;
}
