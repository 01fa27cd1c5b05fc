// A ClearancePoint as a Python dict, for the anatomy and IK bindings.
#pragma once

#include "arrays.hpp"
#include "ctrkit/clearance.hpp"

namespace ctrkit::py {

inline nb::dict clearance_point_dict(const ClearancePoint& c) {
  OutArray point = new_array({3}), normal = new_array({3}), anatomy = new_array({3}), surface = new_array({3});
  for (int k = 0; k < 3; ++k) {
    point.data()[k] = c.point[k];
    normal.data()[k] = c.normal[k];
    anatomy.data()[k] = c.anatomy_point[k];
    surface.data()[k] = c.surface_point[k];
  }
  return dict_of("clearance", c.clearance, "arc_length", c.s, "tube", c.tube, "radius", c.radius,
                 "point", point, "normal", normal, "anatomy_point", anatomy, "surface_point", surface,
                 "mesh", c.mesh);
}

}  // namespace ctrkit::py
