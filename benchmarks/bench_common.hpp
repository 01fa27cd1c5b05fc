// Timing helpers for the benchmarks: per-call samples, medians and percentiles.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "ctrkit/robot.hpp"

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

/// Joint vectors uniform in the limits (rotations in [-pi, pi]) and, by rejection,
/// inside the coupled limits.
inline std::vector<double> random_joints(const Robot& r, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<double> q(static_cast<size_t>(r.num_joints()));
  do {
    for (int i = 0; i < r.num_tubes(); ++i) q[static_cast<size_t>(i)] = (2 * U(rng) - 1) * M_PI;
    for (size_t j = 0; j < r.description().translations.size(); ++j) {
      const TranslationJoint& t = r.description().translations[j];
      q[static_cast<size_t>(r.num_tubes()) + j] = t.lower + (t.upper - t.lower) * U(rng);
    }
  } while (!r.check_joints(q.data(), r.num_joints()).empty());
  return q;
}

}  // namespace ctrkit::bench
