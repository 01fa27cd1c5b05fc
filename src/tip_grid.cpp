#include "ctrkit/tip_grid.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include <Eigen/LU>

namespace ctrkit {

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
        out.det[r] = u > 0 ? angle_map_jacobian(sol, n).partialPivLu().determinant() : 1.0;
      }
    }
  });
}

}  // namespace ctrkit
