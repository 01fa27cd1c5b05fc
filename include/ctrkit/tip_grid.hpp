// Many tip initial-value solves at once, on all cores: the data sets of the
// functional approximation. Rows are independent, so the results are the same
// whatever the number of threads.
#pragma once

#include "ctrkit/tip_ivp.hpp"

namespace ctrkit {

struct TipGridOutput {
  double* alpha = nullptr;    ///< rows x (n-1): input angles alpha_2..n(0)
  double* tip = nullptr;      ///< rows x 6: position, tangent (reduced frame g1)
  double* det = nullptr;      ///< rows: det(d alpha / d psi); <= 0 where the map folds (may be null)
  double* rotation = nullptr; ///< rows x 9: the tip frame's rotation, row-major (may be null)
};

/// Solves rows of (psi_2..n, free translations), split over `threads` threads
/// (<= 0: all cores; parallel_rows.hpp).
void solve_tip_grid(const Robot& robot, const IntegrationSettings& settings, const double* psi,
                    const double* translations, long rows, int threads, const TipGridOutput& out);

}  // namespace ctrkit
