#include "ctrkit/tip_grid.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace ctrkit {
namespace {

// Determinant of a small matrix by Gaussian elimination with partial pivoting.
double determinant(int n, double (*a)[kMaxTubes]) {
  double det = 1.0;
  for (int c = 0; c < n; ++c) {
    int p = c;
    for (int r = c + 1; r < n; ++r)
      if (std::fabs(a[r][c]) > std::fabs(a[p][c])) p = r;
    if (a[p][c] == 0.0) return 0.0;
    if (p != c) {
      for (int k = 0; k < n; ++k) std::swap(a[c][k], a[p][k]);
      det = -det;
    }
    det *= a[c][c];
    for (int r = c + 1; r < n; ++r) {
      const double f = a[r][c] / a[c][c];
      for (int k = c; k < n; ++k) a[r][k] -= f * a[c][k];
    }
  }
  return det;
}

}  // namespace

void parallel_for(long count, int threads, const std::function<void(long, long)>& fn) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = static_cast<int>(std::min<long>(threads, std::max<long>(count, 1)));
  if (threads <= 1) {
    fn(0, count);
    return;
  }
  std::vector<std::thread> pool;
  std::exception_ptr error;
  std::mutex mutex;
  for (int t = 0; t < threads; ++t) {
    const long begin = count * t / threads, end = count * (t + 1) / threads;
    pool.emplace_back([&, begin, end] {
      try {
        fn(begin, end);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
      }
    });
  }
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

void solve_tip_grid(const Robot& robot, const IntegrationSettings& settings, const double* psi,
                    const double* translations, long rows, int threads, const TipGridOutput& out) {
  const int n = robot.num_tubes(), nf = robot.num_free_translations(), u = n - 1;
  parallel_for(rows, threads, [&](long begin, long end) {
    TipSolver solver(robot, settings);
    TipSolution sol;
    double full[kMaxTubes] = {};
    const unsigned what = kTipShape | (out.det != nullptr ? kTipSensitivity : 0u);
    for (long r = begin; r < end; ++r) {
      solver.set_free_translations(translations + r * nf);
      for (int i = 1; i < n; ++i) full[i] = psi[r * u + i - 1];
      solver.solve(full, what, sol);
      for (int i = 1; i < n; ++i) out.alpha[r * u + i - 1] = sol.alpha[i];
      const Vec3 t = sol.tip.R.col(2);
      for (int k = 0; k < 3; ++k) {
        out.tip[r * 6 + k] = sol.tip.p[k];
        out.tip[r * 6 + 3 + k] = t[k];
      }
      if (out.det != nullptr) {
        double a[kMaxTubes][kMaxTubes];
        for (int i = 0; i < u; ++i)
          for (int k = 0; k < u; ++k) a[i][k] = sol.dproximal[i + 1][k + 1] - sol.dproximal[0][k + 1];
        out.det[r] = u > 0 ? determinant(u, a) : 1.0;
      }
    }
  });
}

}  // namespace ctrkit
