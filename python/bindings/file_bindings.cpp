// Plant and scene files: read and checked in C++ (src/control/plant_file.cpp,
// src/scene_file.cpp), and any input file read without trusting it (read_input_file);
// their errors are ctrkit.errors' (error_bindings.cpp).
#include <nanobind/stl/array.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "arrays.hpp"
#include "ctrkit/control/plant_file.hpp"
#include "ctrkit/input_file.hpp"
#include "ctrkit/scene_file.hpp"

namespace ctrkit::py {
using namespace ctrkit::control;

void bind_files(nb::module_& m) {
  m.def(
      "read_input_file",
      [](const std::string& path, std::size_t max_bytes, const std::string& kind) {
        std::string bytes;
        {
          nb::gil_scoped_release release;
          bytes = read_input_file(path, max_bytes, kind);
        }
        return nb::bytes(bytes.data(), bytes.size());
      },
      nb::arg("path"), nb::arg("max_bytes"), nb::arg("kind"),
      "The bytes of a regular file of at most max_bytes (InputError naming the file otherwise).");
  m.def("load_plant_file", &load_plant_file, nb::arg("path"), "Reads and checks a plant YAML file.");
  m.def("parse_plant_yaml", &parse_plant_yaml, nb::arg("text"), nb::arg("source_name"));

  nb::class_<SceneDie>(m, "SceneDie")
      .def_ro("center", &SceneDie::center)
      .def_ro("inradius", &SceneDie::inradius)
      .def_ro("rotation", &SceneDie::rotation, "row-major 3x3")
      .def_ro("post_top", &SceneDie::post_top)
      .def_ro("beads", &SceneDie::beads);
  nb::class_<SceneAnatomy>(m, "SceneAnatomy")
      .def_ro("mesh", &SceneAnatomy::mesh)
      .def_ro("path", &SceneAnatomy::path, "the mesh file, resolved against the scene file's folder")
      .def_ro("units", &SceneAnatomy::units)
      .def_ro("scale", &SceneAnatomy::scale, "m per mesh unit")
      .def_ro("inside", &SceneAnatomy::inside)
      .def_ro("position", &SceneAnatomy::position)
      .def_ro("rotation", &SceneAnatomy::rotation, "row-major 3x3");
  nb::class_<BeadScene>(m, "BeadScene")
      .def_ro("name", &BeadScene::name)
      .def_ro("robot", &BeadScene::robot)
      .def_ro("bead_diameter", &BeadScene::bead_diameter)
      .def_ro("dice", &BeadScene::dice)
      .def_ro("anatomy", &BeadScene::anatomy)
      .def_ro("clearance", &BeadScene::clearance);
  m.def("load_scene_file", &load_scene_file, nb::arg("path"), "Reads and checks a bead scene YAML file.");
  m.def("parse_scene_yaml", &parse_scene_yaml, nb::arg("text"), nb::arg("source_name"));
}

}  // namespace ctrkit::py
