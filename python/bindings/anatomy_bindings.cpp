// The anatomy (meshes, exact distances, the distance grid) and the backbone's
// clearance (src/anatomy.cpp, src/clearance.cpp). Python reads the mesh files
// (trimesh) and hands the arrays here, where they are checked.
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <memory>
#include <optional>

#include "arrays.hpp"
#include "clearance_dict.hpp"
#include "ctrkit/clearance.hpp"

namespace ctrkit::py {
namespace {

using InIndex = nb::ndarray<const long, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

void put3(double* out, const Vec3& v) {
  for (int k = 0; k < 3; ++k) out[k] = v[k];
}

AnatomySide side_of(const std::string& side) {
  if (side == "inside") return AnatomySide::kInside;
  if (side == "outside") return AnatomySide::kOutside;
  throw std::invalid_argument("side must be 'inside' or 'outside', got '" + side + "'");
}

// Points (N x 3) -> distance, closest point, normal, triangle or mesh per row.
template <class Query>
nb::dict surface_points(InMatrix x, Query query) {
  require_columns(x, 3, "point array");
  const size_t rows = x.shape(0);
  OutArray d = new_array({rows}), p = new_array({rows, 3}), n = new_array({rows, 3});
  auto tri = new_array_of<long>({rows});
  auto mesh = new_array_of<int>({rows});
  {
    nb::gil_scoped_release release;
    for (size_t r = 0; r < rows; ++r) {
      const SurfacePoint sp = query(Vec3(x.data()[3 * r], x.data()[3 * r + 1], x.data()[3 * r + 2]));
      d.data()[r] = sp.distance;
      put3(p.data() + 3 * r, sp.point);
      put3(n.data() + 3 * r, sp.normal);
      tri.data()[r] = sp.triangle;
      mesh.data()[r] = sp.mesh;
    }
  }
  return dict_of("distance", d, "point", p, "normal", n, "triangle", tri, "mesh", mesh);
}

void check_q(const Robot& robot, InVector q) {
  if (static_cast<int>(q.shape(0)) != robot.num_joints())
    throw std::invalid_argument("joints must have " + std::to_string(robot.num_joints()) + " values, got " +
                                std::to_string(q.shape(0)));
  const std::string err = robot.check_joints(q.data(), robot.num_joints(), false);
  if (!err.empty()) throw std::invalid_argument(err);
}

nb::dict evaluate(JointClearance& e, InVector q, double threshold, bool gradient) {
  const Robot& robot = e.robot();
  check_q(robot, q);
  const size_t nj = static_cast<size_t>(robot.num_joints());
  const ClearanceResult* r;
  {
    nb::gil_scoped_release release;
    r = e.at(q.data(), threshold);
  }
  if (r == nullptr) return dict_of("converged", false, "valid", false);
  nb::list minima;
  for (int k = 0; k < r->num_minima; ++k) minima.append(clearance_point_dict(r->minima[k]));
  nb::dict d = dict_of("converged", true, "valid", r->valid, "closest", clearance_point_dict(r->closest),
                       "minima", minima, "samples", r->samples);
  if (gradient) {
    OutArray g = new_array({static_cast<size_t>(r->num_minima), nj});
    {
      nb::gil_scoped_release release;
      e.gradients(q.data(), g.data());
    }
    d["gradient"] = g;
  }
  return d;
}

// Clearances of many joint vectors (N x nj), threshold +infinity: the smallest
// clearance per row (NaN where the FK does not converge).
OutArray evaluate_batch(JointClearance& e, InMatrix q) {
  const Robot& robot = e.robot();
  require_columns(q, static_cast<size_t>(robot.num_joints()), "joint array");
  const size_t rows = q.shape(0), nj = static_cast<size_t>(robot.num_joints());
  for (size_t r = 0; r < rows; ++r) {
    const std::string err = robot.check_joints(q.data() + r * nj, robot.num_joints(), false);
    if (!err.empty()) throw std::invalid_argument("row " + std::to_string(r) + ": " + err);
  }
  OutArray out = new_array({rows});
  {
    nb::gil_scoped_release release;
    e.smallest(q.data(), rows, out.data());
  }
  return out;
}

}  // namespace

void bind_anatomy(nb::module_& m) {
  nb::exception<AnatomyError>(m, "AnatomyError", PyExc_ValueError);
  m.attr("MESH_MAX_TRIANGLES") = MeshLimits().max_triangles;

  nb::class_<AnatomyMesh>(m, "AnatomyMesh")
      .def("__init__",
           [](AnatomyMesh* self, const std::string& name, InMatrix vertices, InIndex triangles,
              const std::string& side, long max_triangles) {
             require_columns(vertices, 3, "vertex array");
             if (triangles.shape(1) != 3) throw std::invalid_argument("triangle array must have 3 columns");
             MeshLimits limits;
             limits.max_triangles = max_triangles;
             nb::gil_scoped_release release;
             new (self) AnatomyMesh(name, vertices.data(), static_cast<long>(vertices.shape(0)), triangles.data(),
                                    static_cast<long>(triangles.shape(0)), side_of(side), limits);
           },
           nb::arg("name"), nb::arg("vertices"), nb::arg("triangles"), nb::arg("side"),
           nb::arg("max_triangles") = MeshLimits().max_triangles,
           "Checks a mesh (vertices N x 3 in m, base frame; triangles M x 3) and builds its hierarchy.")
      .def_prop_ro("name", &AnatomyMesh::name)
      .def_prop_ro("side", [](const AnatomyMesh& a) { return a.side() == AnatomySide::kInside ? "inside" : "outside"; })
      .def_prop_ro("closed", &AnatomyMesh::closed)
      .def_prop_ro("volume", &AnatomyMesh::volume)
      .def_prop_ro("num_triangles", &AnatomyMesh::num_triangles)
      .def_prop_ro("num_vertices", &AnatomyMesh::num_vertices)
      .def("vertices",
           [](const AnatomyMesh& a) {
             OutArray v = new_array({static_cast<size_t>(a.num_vertices()), 3});
             for (size_t k = 0; k < a.vertices().size(); ++k) put3(v.data() + 3 * k, a.vertices()[k]);
             return v;
           })
      .def("triangles",
           [](const AnatomyMesh& a) {
             auto t = new_array_of<long>({static_cast<size_t>(a.num_triangles()), 3});
             for (size_t k = 0; k < a.triangles().size(); ++k)
               for (int j = 0; j < 3; ++j) t.data()[3 * k + j] = a.triangles()[k][static_cast<size_t>(j)];
             return t;
           })
      .def("closest",
           [](const AnatomyMesh& a, InMatrix x) {
             return surface_points(x, [&](const Vec3& p) {
               SurfacePoint sp;
               if (!a.closest(p, sp)) sp.distance = NAN;
               return sp;
             });
           })
      .def("closest_brute_force",
           [](const AnatomyMesh& a, InMatrix x) {
             return surface_points(x, [&](const Vec3& p) { return a.closest_brute_force(p); });
           });

  nb::class_<Anatomy>(m, "Anatomy")
      .def(nb::init<>())
      .def("add", &Anatomy::add, nb::arg("mesh"))
      .def_prop_ro("num_meshes", &Anatomy::num_meshes)
      .def(
          "mesh",
          [](const Anatomy& a, int k) -> const AnatomyMesh& {
            if (k < 0 || k >= a.num_meshes())
              throw nb::index_error(("mesh " + std::to_string(k) + " of " + std::to_string(a.num_meshes())).c_str());
            return a.mesh(k);
          },
          nb::arg("k"), nb::rv_policy::reference_internal, "The k-th mesh (0-based).")
      .def_prop_ro("num_triangles", &Anatomy::num_triangles)
      .def("exact", [](const Anatomy& a, InMatrix x) { return surface_points(x, [&](const Vec3& p) { return a.exact(p); }); })
      .def("build_field",
           [](Anatomy& a, double spacing, double band, int threads) {
             AnatomyFieldSettings s;
             s.spacing = spacing;
             s.band = band;
             s.threads = threads;
             nb::gil_scoped_release release;
             a.build_field(s);
           },
           nb::arg("spacing") = AnatomyFieldSettings().spacing, nb::arg("band") = AnatomyFieldSettings().band,
           nb::arg("threads") = 0)
      .def("field_info",
           [](const Anatomy& a) {
             const AnatomyFieldInfo& i = a.field_info();
             return dict_of("built", i.built, "spacing", i.spacing, "band", i.band, "bricks", i.bricks,
                            "fine_bricks", i.fine_bricks, "fine_nodes", i.fine_nodes, "bytes", i.bytes,
                            "seconds", i.seconds);
           })
      .def("field", [](const Anatomy& a, InMatrix x) {
        require_columns(x, 3, "point array");
        const size_t rows = x.shape(0);
        OutArray d = new_array({rows}), g = new_array({rows, 3});
        {
          nb::gil_scoped_release release;
          for (size_t r = 0; r < rows; ++r) {
            Vec3 grad;
            d.data()[r] = a.field(Vec3(x.data()[3 * r], x.data()[3 * r + 1], x.data()[3 * r + 2]), &grad);
            put3(g.data() + 3 * r, grad);
          }
        }
        return dict_of("distance", d, "gradient", g);
      });

  nb::class_<JointClearance>(m, "BackboneClearance")
      .def("__init__",
           [](JointClearance* self, const Robot& robot, std::shared_ptr<Anatomy> anatomy, bool exact,
              double coarse_spacing, double sample_spacing) {
             ClearanceSettings s;
             s.exact = exact;
             s.coarse_spacing = coarse_spacing;
             s.sample_spacing = sample_spacing;
             new (self) JointClearance(robot, std::move(anatomy), s);
           },
           nb::arg("robot"), nb::arg("anatomy"), nb::arg("exact") = true,
           nb::arg("coarse_spacing") = ClearanceSettings().coarse_spacing,
           nb::arg("sample_spacing") = ClearanceSettings().sample_spacing, nb::keep_alive<1, 2>())
      .def("evaluate", &evaluate, nb::arg("q"), nb::arg("threshold") = INFINITY, nb::arg("gradient") = false,
           "The clearance at joints q: {converged, valid, closest, minima, samples[, gradient]}.")
      .def("evaluate_batch", &evaluate_batch, nb::arg("q"), "The smallest clearance of each row of q (N x nj).")
      .def("backbone", [](JointClearance& e, InVector s) {
        const size_t rows = s.shape(0);
        OutArray p = new_array({rows, 3});
        for (size_t r = 0; r < rows; ++r) {
          Vec3 x, t;
          e.clearance().backbone_at(s.data()[r], x, t);
          put3(p.data() + 3 * r, x);
        }
        return p;
      });
}

}  // namespace ctrkit::py
