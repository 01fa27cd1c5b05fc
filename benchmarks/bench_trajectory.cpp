// Cost of sampling a recorded master trajectory per loop cycle over an hour-long
// recording (1 kHz samples, linear): with the loop's cursor (O(1) amortised) and
// with a fresh search each cycle (cursor reset to 0: a scan from the first
// waypoint, as before issue 9). Prints one row per 10 minutes of the recording.
//
//   build/bench/benchmarks/bench_trajectory [minutes=60]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "ctrkit/control/trajectory.hpp"

using namespace ctrkit;
using namespace ctrkit::control;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const int minutes = argc > 1 ? std::atoi(argv[1]) : 60;
  const std::size_t n = static_cast<std::size_t>(minutes) * 60 * 1000 + 2000;  // recorded at 1 kHz, 2 s spare
  std::vector<double> t(n), p(3 * n, 0.0), tan(3 * n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    t[k] = k * 1e-3;
    p[3 * k] = 0.002 * static_cast<double>(k % 1000) / 1000.0;
    p[3 * k + 2] = 0.15;
    tan[3 * k + 2] = 1.0;
  }
  const MasterTrajectory m = MasterTrajectory::waypoints(t, p, tan, true);
  std::printf("%d min recorded at 1 kHz (%zu waypoints); us per sample (median of 1000 cycles with the cursor,\n"
              "of 5 with a fresh search), loop time 0.5 ms after each waypoint\n", minutes, n);
  std::printf("  at min   cursor (the loop)   fresh search (before)\n");
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  double pos[3], tt[3], sink = 0;
  std::size_t cursor = 0;
  for (int at = 0; at <= minutes; at += 10) {
    const double t0 = at * 60.0 + 0.0005;
    // The loop's cursor: 1000 consecutive cycles from t0 (the cursor is carried from the previous rows).
    std::size_t c = cursor;
    std::vector<double> us;
    for (int k = 0; k < 1000; ++k) {
      const auto a = Clock::now();
      m.sample(t0 + k * 1e-3, c, pos, tt);
      us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
      sink += pos[0];
    }
    const double with_cursor = median(us);
    cursor = c;
    // A fresh search each cycle: the scan from the start (5 cycles: it is slow).
    us.clear();
    for (int k = 0; k < 5; ++k) {
      std::size_t fresh = 0;
      const auto a = Clock::now();
      m.sample(t0 + k * 1e-3, fresh, pos, tt);
      us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
      sink += pos[0];
    }
    const double fresh = median(us);
    std::printf("  %6d   %14.3f      %14.1f\n", at, with_cursor, fresh);
  }
  std::printf("(checksum %g)\n", sink);
  return 0;
}
