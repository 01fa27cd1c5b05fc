// Frames and backbone shapes to numpy, shared by the unloaded and loaded
// kinematics bindings.
#pragma once

#include <vector>

#include "arrays.hpp"
#include "ctrkit/shape.hpp"

namespace ctrkit::py {

/// Writes a transform as position[3] and row-major rotation[9].
inline void copy_transform(const Transform& t, double* position, double* rotation) {
  for (int r = 0; r < 3; ++r) {
    position[r] = t.p[r];
    for (int c = 0; c < 3; ++c) rotation[3 * r + c] = t.R(r, c);
  }
}

/// A backbone as {"position" (m, 3), "rotation" (m, 3, 3), "theta" (m, n),
/// "present" (m, n) bool}.
inline nb::dict frames_to_dict(const std::vector<BackboneFrame>& frames, int num_tubes) {
  const size_t m = frames.size(), n = static_cast<size_t>(num_tubes);
  OutArray position = new_array({m, 3}), rotation = new_array({m, 3, 3}), theta = new_array({m, n});
  auto present = new_array_of<bool>({m, n});
  for (size_t k = 0; k < m; ++k) {
    copy_transform(frames[k].frame, position.data() + 3 * k, rotation.data() + 9 * k);
    for (size_t i = 0; i < n; ++i) {
      theta.data()[k * n + i] = frames[k].theta[i];
      present.data()[k * n + i] = (frames[k].present >> i) & 1u;
    }
  }
  return dict_of("position", position, "rotation", rotation, "theta", theta, "present", present);
}

}  // namespace ctrkit::py
