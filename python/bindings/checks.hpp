// Input checks shared by the binding files: one message for one mistake.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include "arrays.hpp"
#include "ctrkit/robot.hpp"

namespace ctrkit::py {

/// Rows of distal angles psi_2..n and free translation offsets for tip solves:
/// shapes, finite angles, translations within kMaxTranslation. Returns the rows.
inline size_t check_tip_inputs(const Robot& robot, const InMatrix& psi, const InMatrix& translations) {
  const size_t n = static_cast<size_t>(robot.num_tubes());
  const size_t nf = static_cast<size_t>(robot.num_free_translations());
  require_columns(psi, n - 1, "distal angle array");
  require_columns(translations, nf, "translation array");
  const size_t rows = psi.shape(0);
  if (translations.shape(0) != rows)
    throw InputError("distal angle and translation arrays must have the same rows");
  for (size_t k = 0; k < rows * (n - 1); ++k)
    if (!std::isfinite(psi.data()[k]))
      throw InputError("row " + std::to_string(k / (n - 1)) + ": distal angles must be finite");
  for (size_t k = 0; k < rows * nf; ++k)
    if (!(std::fabs(translations.data()[k]) <= kMaxTranslation))
      throw InputError("row " + std::to_string(k / nf) +
                       ": translations must be finite and within 1000 m");
  return rows;
}

}  // namespace ctrkit::py
