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
  file_bindings.cpp
  design_bindings.cpp
  anatomy_bindings.cpp
  error_bindings.cpp
)
target_link_libraries(_core PRIVATE ctrkit)
install(TARGETS _core LIBRARY DESTINATION ctrkit)
# yaml-cpp is a shared library. From the cmeel-yaml-cpp package it lives in
# site-packages/cmeel.prefix/lib, beside this module's site-packages/ctrkit/: the
# installed module finds it there (cmeel-yaml-cpp is a run-time dependency).
# A system yaml-cpp is found by the dynamic loader as usual.
if(CTRKIT_YAML_CPP_LOCATION MATCHES "/cmeel\\.prefix/")
  set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib")
endif()
