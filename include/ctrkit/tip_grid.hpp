// Many tip initial-value solves at once, on all cores: the data sets of the
// functional approximation. Rows are independent, so the results are the same
// whatever the number of threads.
#pragma once

#include <functional>

#include "ctrkit/tip_ivp.hpp"

namespace ctrkit {

struct TipGridOutput {
  double* alpha = nullptr;    ///< rows x (n-1): input angles alpha_2..n(0)
  double* tip = nullptr;      ///< rows x 6: position, tangent (reduced frame g1)
  double* det = nullptr;      ///< rows: det(d alpha / d psi); <= 0 where the map folds (may be null)
};

/// Solves rows of (psi_2..n, free translations). `threads` <= 0: all cores.
void solve_tip_grid(const Robot& robot, const IntegrationSettings& settings, const double* psi,
                    const double* translations, long rows, int threads, const TipGridOutput& out);

/// Runs fn(begin, end) over [0, count) split into contiguous chunks on `threads`
/// threads (<= 0: hardware concurrency); rethrows the first exception.
void parallel_for(long count, int threads, const std::function<void(long, long)>& fn);

}  // namespace ctrkit
