// The newest value of something, shared between threads without locks on the
// reader's side: a seqlock that any number of threads may write and whose
// reader never blocks and never spins unboundedly (the 1 kHz loop reads it).
//
// Writers serialise among themselves: a writer takes the slot by turning the
// sequence odd with a compare-and-swap and waits (yielding) while another
// writer holds it; a copy takes tens of nanoseconds. The reader tries a bounded
// number of times and otherwise reports kBusy, which the loop treats as "no
// fresh command this cycle". The payload lives in relaxed atomic words (the
// data-race-free seqlock of Boehm, "Can seqlocks get along with programming
// language memory models?", 2012), so ThreadSanitizer sees no race.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstring>
#include <thread>
#include <type_traits>

namespace ctrkit::control {

template <class T>
class Mailbox {
  static_assert(std::is_trivially_copyable_v<T>, "Mailbox holds plain values");
  static constexpr std::size_t kWords = (sizeof(T) + 7) / 8;

 public:
  enum class Read { kOk, kEmpty, kBusy };

  /// Any thread. Never fails; waits only for another writer's copy.
  void store(const T& value) noexcept {
    std::uint64_t words[kWords] = {};
    std::memcpy(words, &value, sizeof(T));
    std::uint64_t s = seq_.load(std::memory_order_relaxed);
    for (unsigned spins = 0;; ++spins) {
      if ((s & 1u) == 0 &&
          seq_.compare_exchange_weak(s, s + 1, std::memory_order_acquire, std::memory_order_relaxed))
        break;
      if (spins > 64) std::this_thread::yield();  // another writer was preempted mid-copy
      s = seq_.load(std::memory_order_relaxed);
    }
    std::atomic_thread_fence(std::memory_order_release);  // the payload stores stay after the odd sequence
    for (std::size_t k = 0; k < kWords; ++k) words_[k].store(words[k], std::memory_order_relaxed);
    seq_.store(s + 2, std::memory_order_release);
  }

  /// Any thread; never blocks: at most `max_tries` attempts. kEmpty before the
  /// first store, kBusy when every attempt overlapped a write.
  Read try_load(T& out, int max_tries = 16) const noexcept {
    for (int i = 0; i < max_tries; ++i) {
      const std::uint64_t s1 = seq_.load(std::memory_order_acquire);
      if (s1 & 1u) continue;
      std::uint64_t words[kWords];
      for (std::size_t k = 0; k < kWords; ++k) words[k] = words_[k].load(std::memory_order_relaxed);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) != s1) continue;
      if (s1 == 0) return Read::kEmpty;
      std::memcpy(&out, words, sizeof(T));
      return Read::kOk;
    }
    return Read::kBusy;
  }

  /// Completed stores so far.
  std::uint64_t stores() const noexcept { return seq_.load(std::memory_order_acquire) / 2; }

 private:
  std::atomic<std::uint64_t> seq_{0};
  std::atomic<std::uint64_t> words_[kWords] = {};
};

}  // namespace ctrkit::control
