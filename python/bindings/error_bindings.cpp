// The one translation of the core's input errors into Python: ctrkit::InputError
// (and the file errors derived from it) become ctrkit.errors' classes, so that bad
// input reaches the command line as an InputError (exit status 2) wherever it was
// found. std::invalid_argument, InputError's base, is the standard library's name
// for the same thing and is translated alike.
#include <Python.h>

#include <stdexcept>

#include "arrays.hpp"
#include "ctrkit/model_file.hpp"
#include "ctrkit/control/plant_file.hpp"
#include "ctrkit/robot_file.hpp"
#include "ctrkit/scene_file.hpp"

namespace ctrkit::py {
namespace {

void raise(const char* name, const char* what) {
  PyObject* errors = PyImport_ImportModule("ctrkit.errors");
  PyObject* type = errors != nullptr ? PyObject_GetAttrString(errors, name) : nullptr;
  Py_XDECREF(errors);
  if (type == nullptr) return;  // the import's own error stays set
  PyErr_SetString(type, what);
  Py_DECREF(type);
}

}  // namespace

void bind_errors(nb::module_&) {
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const RobotFileError& e) {
      raise("RobotFileError", e.what());
    } catch (const ModelFileError& e) {
      raise("ModelFileError", e.what());
    } catch (const control::PlantFileError& e) {
      raise("PlantFileError", e.what());
    } catch (const SceneFileError& e) {
      raise("SceneError", e.what());
    } catch (const std::invalid_argument& e) {  // InputError and its base
      raise("InputError", e.what());
    }
  });
}

}  // namespace ctrkit::py
