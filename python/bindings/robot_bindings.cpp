#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "arrays.hpp"
#include "ctrkit/robot.hpp"
#include "ctrkit/robot_file.hpp"
#include "ctrkit/robot_json.hpp"

namespace ctrkit::py {

void bind_robot(nb::module_& m) {
  m.attr("MAX_TUBES") = kMaxTubes;

  nb::class_<Section>(m, "Section")
      .def(nb::init<>())
      .def_rw("length", &Section::length)
      .def_rw("curvature", &Section::curvature)
      .def_rw("bending_stiffness", &Section::bending_stiffness)
      .def_rw("torsional_stiffness", &Section::torsional_stiffness);

  nb::class_<Tube>(m, "Tube")
      .def(nb::init<>())
      .def_rw("name", &Tube::name)
      .def_rw("sections", &Tube::sections)
      .def_rw("outer_diameter", &Tube::outer_diameter)
      .def_rw("inner_diameter", &Tube::inner_diameter)
      .def_prop_ro("length", &Tube::length);

  nb::class_<RotationJoint>(m, "RotationJoint")
      .def(nb::init<>())
      .def_rw("name", &RotationJoint::name)
      .def_rw("lower", &RotationJoint::lower)
      .def_rw("upper", &RotationJoint::upper);

  nb::class_<TranslationJoint>(m, "TranslationJoint")
      .def(nb::init<>())
      .def_rw("name", &TranslationJoint::name)
      .def_rw("tubes", &TranslationJoint::tubes)
      .def_rw("relative_to_tube1", &TranslationJoint::relative_to_tube1)
      .def_rw("lower", &TranslationJoint::lower)
      .def_rw("upper", &TranslationJoint::upper);

  nb::class_<CoupledLimits>(m, "CoupledLimits")
      .def(nb::init<>())
      .def_rw("carriage_spacing", &CoupledLimits::carriage_spacing)
      .def_rw("distal_extension", &CoupledLimits::distal_extension);

  nb::class_<RobotDescription>(m, "RobotDescription")
      .def(nb::init<>())
      .def(nb::init<const RobotDescription&>(), nb::arg("other"), "a copy")
      .def_rw("name", &RobotDescription::name)
      .def_rw("tubes", &RobotDescription::tubes)
      .def_rw("rotations", &RobotDescription::rotations)
      .def_rw("translations", &RobotDescription::translations)
      .def_rw("front_plate", &RobotDescription::front_plate)
      .def_rw("coupled", &RobotDescription::coupled)
      .def_rw("ik_gamma", &RobotDescription::ik_gamma)
      .def_rw("relative_stiffness", &RobotDescription::relative_stiffness,
              "stiffnesses are ratios to tube 1's (relative_EI): no loads");

  // Robot files: the one reader (src/robot_file.cpp); its error is ctrkit.RobotFileError (error_bindings.cpp).
  nb::class_<RobotFile>(m, "RobotFile")
      .def_ro("description", &RobotFile::description)
      .def_ro("description_text", &RobotFile::description_text)
      .def_ro("poisson_ratio", &RobotFile::poisson_ratio)
      .def_ro("canonical_json", &RobotFile::canonical_json)
      .def_ro("hash", &RobotFile::hash)
      .def_ro("source", &RobotFile::source);
  m.attr("MAX_ROBOT_FILE_BYTES") = kMaxRobotFileBytes;
  m.def("load_robot_file", &load_robot_file, nb::arg("path"), nb::call_guard<nb::gil_scoped_release>(),
        "Reads and checks a robot YAML file (raises RobotFileError naming file, field and value).");
  m.def("parse_robot_yaml", &parse_robot_yaml, nb::arg("text"), nb::arg("source_name"),
        nb::call_guard<nb::gil_scoped_release>(), "Same, from YAML text.");
  m.def("robot_from_canonical_json", &robot_from_canonical_json, nb::arg("text"), nb::arg("source"),
        "Reads a canonical robot (a model header's 'robot').");

  nb::class_<Robot>(m, "Robot")
      .def(nb::init<RobotDescription>(), nb::arg("description"))
      .def_prop_ro("description", &Robot::description)
      .def_prop_ro("name", &Robot::name)
      .def_prop_ro("num_tubes", &Robot::num_tubes)
      .def_prop_ro("num_joints", &Robot::num_joints)
      .def_prop_ro("num_free_translations", &Robot::num_free_translations)
      .def_prop_ro("free_translations", &Robot::free_translations)
      .def_prop_ro("base_translation", &Robot::base_translation)
      .def_prop_ro("front_plate", &Robot::front_plate)
      .def_prop_ro(
          "coupled_constraints",
          [](const Robot& r) {
            const auto& rows = r.coupled_constraints();
            const size_t m = rows.size(), nj = static_cast<size_t>(r.num_joints());
            OutArray a = new_array({m, nj}), b = new_array({m});
            for (size_t k = 0; k < m; ++k) {
              for (int t = 0; t < rows[k].count; ++t)
                a.data()[k * nj + static_cast<size_t>(rows[k].joint[t])] += rows[k].coef[t];
              b.data()[k] = rows[k].bound;
            }
            return nb::make_tuple(a, b);
          },
          "(A, b): the coupled limits as A q >= b (one row per limit and pair of tubes).")
      .def(
          "describe_constraint", &Robot::describe_constraint, nb::arg("k"),
          "Coupled limit k in words, with the joint names.")
      .def(
          "project_joints",
          [](const Robot& r, InVector q) {
            if (static_cast<int>(q.shape(0)) != r.num_joints())
              throw InputError("expected " + std::to_string(r.num_joints()) +
                               " joint values");
            OutArray out = new_array({q.shape(0)});
            for (size_t j = 0; j < q.shape(0); ++j) out.data()[j] = q.data()[j];
            if (!r.project_joints(out.data()))
              throw InputError("the robot's joint limits admit no joint vector");
            return out;
          },
          nb::arg("q"), "The nearest joints inside the joint limits and the coupled limits.")
      .def("joint_name", &Robot::joint_name)
      .def(
          "check_joints",
          [](const Robot& r, InVector q, bool enforce_limits) {
            return r.check_joints(q.data(), static_cast<int>(q.shape(0)), enforce_limits);
          },
          nb::arg("q"), nb::arg("enforce_limits") = true,
          "Empty string when q is usable, else a message naming the joint.")
      .def(
          "place",
          [](const Robot& r, InVector q) {
            if (static_cast<int>(q.shape(0)) != r.num_joints())
              throw InputError("expected " + std::to_string(r.num_joints()) +
                               " joint values");
            TubePlacement p;
            r.place(q.data(), p);
            const size_t n = static_cast<size_t>(r.num_tubes());
            OutArray theta = new_array({n}), offset = new_array({n});
            for (size_t i = 0; i < n; ++i) {
              theta.data()[i] = p.theta[i];
              offset.data()[i] = p.offset[i];
            }
            return nb::make_tuple(theta, offset, p.l1);
          },
          nb::arg("q"), "(theta, offset d, l1) of the tubes for joints q.");
}

}  // namespace ctrkit::py
