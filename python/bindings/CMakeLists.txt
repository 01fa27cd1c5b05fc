# The private extension module ctrkit._core (nanobind). Only built for Python.
find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT ERROR_QUIET)
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_core NB_STATIC
  module.cpp
  robot_bindings.cpp
  kinematics_bindings.cpp
  loaded_bindings.cpp
  model_bindings.cpp
  ik_bindings.cpp
  control_bindings.cpp
)
target_link_libraries(_core PRIVATE ctrkit)
install(TARGETS _core LIBRARY DESTINATION ctrkit)
