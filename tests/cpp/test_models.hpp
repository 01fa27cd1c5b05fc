// Real-time models for the C++ tests that need one without a fit.
#pragma once

#include <random>
#include <vector>

#include "ctrkit/tip_model.hpp"

namespace ctrkit::testing {

// A smooth synthetic model of dupont2010's joint layout: low orders, decaying
// random coefficients, tangent dominated by +z.
inline TipModel smooth_model(const Robot& r) {
  TranslationBasis b;
  b.pieces = {{-0.075, -0.06, -0.045, -0.036}, {-0.036, -0.027, -0.018}};
  TipModelSpec spec{{2, 2}, {b}};
  const int size = 25, blocks = b.num_blocks();
  std::mt19937 rng(5);
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<double> c(static_cast<size_t>(blocks * size * kModelOutputs), 0.0);
  for (int k = 0; k < blocks; ++k)
    for (int a = 0; a < size; ++a)
      for (int o = 0; o < 6; ++o) {
        const double scale = (o < 3 ? 0.02 : 0.3) / (1 + a);
        c[static_cast<size_t>((k * size + a) * kModelOutputs + o)] = scale * N(rng);
      }
  for (int k = 0; k < blocks; ++k) {
    c[static_cast<size_t>((k * size) * kModelOutputs + 5)] += 1.0;  // t_z
    c[static_cast<size_t>((k * size) * kModelOutputs + 2)] += 0.15;  // z
  }
  return TipModel(r, spec, c);
}

}  // namespace ctrkit::testing
