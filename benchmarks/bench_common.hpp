// Timing helpers for the benchmarks: per-call samples, medians and percentiles.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

namespace ctrkit::bench {

struct Stats {
  double median_us, p99_us, mean_us;
};

inline Stats summarize(std::vector<double> us) {
  std::sort(us.begin(), us.end());
  double sum = 0;
  for (double v : us) sum += v;
  return {us[us.size() / 2], us[std::min(us.size() - 1, us.size() * 99 / 100)], sum / us.size()};
}

/// Times fn(k) for k = 0..count-1, one sample per call of `inner` repetitions.
template <class F>
Stats time_calls(int count, int inner, F&& fn) {
  std::vector<double> samples;
  samples.reserve(static_cast<size_t>(count));
  for (int k = 0; k < count; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < inner; ++r) fn(k);
    const auto t1 = std::chrono::steady_clock::now();
    samples.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / inner);
  }
  return summarize(samples);
}

inline void print(const char* name, const Stats& s) {
  std::printf("%-44s median %8.3f us   p99 %8.3f us   mean %8.3f us\n", name, s.median_us, s.p99_us,
              s.mean_us);
}

}  // namespace ctrkit::bench
