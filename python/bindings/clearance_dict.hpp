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
  nb::dict d;
  d["clearance"] = c.clearance;
  d["arc_length"] = c.s;
  d["tube"] = c.tube;
  d["radius"] = c.radius;
  d["point"] = point;
  d["normal"] = normal;
  d["anatomy_point"] = anatomy;
  d["surface_point"] = surface;
  d["mesh"] = c.mesh;
  return d;
}

}  // namespace ctrkit::py
