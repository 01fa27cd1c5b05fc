#include "ctrkit/control/telemetry.hpp"

#include <algorithm>

namespace ctrkit::control {

TelemetryRing::TelemetryRing(std::size_t capacity) {
  std::size_t c = 1;
  while (c < capacity) c <<= 1;
  buf_.resize(c);
  mask_ = c - 1;
}

bool TelemetryRing::push(const Telemetry& t) noexcept {
  const std::uint64_t head = idx_.head.load(std::memory_order_relaxed);
  if (head - idx_.tail.load(std::memory_order_acquire) > mask_) {
    idx_.dropped.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  buf_[head & mask_] = t;
  idx_.head.store(head + 1, std::memory_order_release);
  return true;
}

std::size_t TelemetryRing::pop(Telemetry* out, std::size_t max) {
  std::lock_guard<std::mutex> one_consumer(consumers_);
  const std::uint64_t tail = idx_.tail.load(std::memory_order_relaxed);
  const std::uint64_t head = idx_.head.load(std::memory_order_acquire);
  const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(head - tail, max));
  for (std::size_t k = 0; k < n; ++k) out[k] = buf_[(tail + k) & mask_];
  idx_.tail.store(tail + n, std::memory_order_release);
  return n;
}

}  // namespace ctrkit::control
