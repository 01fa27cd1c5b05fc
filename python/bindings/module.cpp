// ctrkit._core: the C++ core exposed to Python. Private: use the ctrkit package.
#include <nanobind/nanobind.h>

namespace nb = nanobind;

namespace ctrkit::py {
void bind_robot(nb::module_& m);
void bind_kinematics(nb::module_& m);
void bind_loaded(nb::module_& m);
void bind_model(nb::module_& m);
void bind_ik(nb::module_& m);
void bind_control(nb::module_& m);
void bind_files(nb::module_& m);
void bind_design(nb::module_& m);
void bind_anatomy(nb::module_& m);
void bind_errors(nb::module_& m);
}  // namespace ctrkit::py

NB_MODULE(_core, m) {
  m.doc() = "ctrkit C++ core (private; use the ctrkit package)";
  ctrkit::py::bind_robot(m);
  ctrkit::py::bind_kinematics(m);
  ctrkit::py::bind_loaded(m);
  ctrkit::py::bind_model(m);
  ctrkit::py::bind_ik(m);
  ctrkit::py::bind_control(m);
  ctrkit::py::bind_files(m);
  ctrkit::py::bind_design(m);
  ctrkit::py::bind_anatomy(m);
  ctrkit::py::bind_errors(m);
}
