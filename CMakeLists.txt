cmake_minimum_required(VERSION 3.18)
project(ctrkit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)  # before any target uses CMAKE_INSTALL_INCLUDEDIR

option(CTRKIT_BUILD_TESTS "Build the C++ tests (GoogleTest)" OFF)
option(CTRKIT_BUILD_BENCHMARKS "Build the C++ benchmarks" OFF)
option(CTRKIT_BUILD_PYTHON "Build the Python extension ctrkit._core" ${SKBUILD})

# Eigen: from the cmeel-eigen Python package when present (pip builds), else the system.
find_package(Python 3.9 COMPONENTS Interpreter)
if(Python_Interpreter_FOUND)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                  OUTPUT_VARIABLE CTRKIT_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET RESULT_VARIABLE _cmeel_rc)
  if(_cmeel_rc EQUAL 0 AND EXISTS "${CTRKIT_CMEEL_PREFIX}")
    list(APPEND CMAKE_PREFIX_PATH "${CTRKIT_CMEEL_PREFIX}")
  endif()
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
message(STATUS "ctrkit: Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")

# yaml-cpp (robot, plant and scene files): from the cmeel-yaml-cpp Python package
# (the cmeel prefix above) when present, else the system's. A shared library: the
# Python extension finds it at run time through its RPATH (python/bindings).
find_package(yaml-cpp 0.7 REQUIRED CONFIG)
if(TARGET yaml-cpp::yaml-cpp)
  set(CTRKIT_YAML_CPP yaml-cpp::yaml-cpp)
else()
  set(CTRKIT_YAML_CPP yaml-cpp)  # yaml-cpp 0.7 exports the target without a namespace
endif()
get_target_property(CTRKIT_YAML_CPP_LOCATION ${CTRKIT_YAML_CPP} LOCATION)
message(STATUS "ctrkit: yaml-cpp ${yaml-cpp_VERSION} from ${CTRKIT_YAML_CPP_LOCATION}")

# nlohmann/json (model-file headers; header-only, used inside src/ only, so that
# the installed headers need only Eigen): from the nlohmann-json Python package
# when present (pip builds), else the system's.
set(CTRKIT_NLOHMANN_INCLUDE "")
if(Python_Interpreter_FOUND)
  execute_process(COMMAND "${Python_EXECUTABLE}" -c
                  "import nlohmann_json, os; print(os.path.join(os.path.dirname(nlohmann_json.__file__), 'include'))"
                  OUTPUT_VARIABLE _nlohmann_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET RESULT_VARIABLE _nlohmann_rc)
  if(_nlohmann_rc EQUAL 0 AND EXISTS "${_nlohmann_dir}/nlohmann/json.hpp")
    set(CTRKIT_NLOHMANN_INCLUDE "${_nlohmann_dir}")
  endif()
endif()
add_library(ctrkit_nlohmann_json INTERFACE)
if(CTRKIT_NLOHMANN_INCLUDE)
  target_include_directories(ctrkit_nlohmann_json SYSTEM INTERFACE "${CTRKIT_NLOHMANN_INCLUDE}")
  message(STATUS "ctrkit: nlohmann/json from ${CTRKIT_NLOHMANN_INCLUDE}")
else()
  find_package(nlohmann_json 3.9 REQUIRED CONFIG)
  target_link_libraries(ctrkit_nlohmann_json INTERFACE nlohmann_json::nlohmann_json)
  message(STATUS "ctrkit: nlohmann/json ${nlohmann_json_VERSION} from ${nlohmann_json_DIR}")
endif()

# The shipped robot files, for the C++ tests and examples (installed with the package).
set(CTRKIT_ROBOTS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/python/ctrkit/robots")

add_library(ctrkit
  src/robot.cpp
  src/segments.cpp
  src/tip_ivp.cpp
  src/forward_kinematics.cpp
  src/stability.cpp
  src/loaded_kinematics.cpp
  src/shape.cpp
  src/tip_grid.cpp
  src/tip_lanes.cpp
  src/batch.cpp
  src/number_text.cpp
  src/file_input.cpp
  src/sha256.cpp
  src/json_input.cpp
  src/yaml_input.cpp
  src/robot_json.cpp
  src/robot_file.cpp
  src/scene_file.cpp
  src/tip_model.cpp
  src/model_file.cpp
  src/inverse_kinematics.cpp
  src/exact_ik.cpp
  src/ik_batch.cpp
  src/task_reach.cpp
  src/anatomy.cpp
  src/clearance.cpp
  src/control/loop_settings.cpp
  src/control/plant_file.cpp
  src/control/pid.cpp
  src/control/telemetry.cpp
  src/control/trajectory.cpp
  src/control/safety.cpp
  src/control/tip_load.cpp
  src/control/cycle_ik.cpp
  src/control/command_follower.cpp
  src/control/plant_checks.cpp
  src/control/simulated_plant.cpp
  src/control/external_plant.cpp
  src/control/cycle.cpp
  src/control/realtime_thread.cpp
  src/control/control_loop.cpp
  src/control/udp_master.cpp
  src/control/udp_socket.cpp
)
find_package(Threads REQUIRED)
target_link_libraries(ctrkit PUBLIC Threads::Threads)
add_library(ctrkit::ctrkit ALIAS ctrkit)
target_include_directories(ctrkit PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ctrkit PUBLIC Eigen3::Eigen)
target_link_libraries(ctrkit PRIVATE ${CTRKIT_YAML_CPP} $<BUILD_INTERFACE:ctrkit_nlohmann_json>)
target_compile_features(ctrkit PUBLIC cxx_std_17)
set_target_properties(ctrkit PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # No errno from libm calls lets sqrt and friends inline; IEEE semantics stay.
  target_compile_options(ctrkit PRIVATE -Wall -Wextra -fno-math-errno)
endif()

# The C++ package: library, headers and ctrkitConfig.cmake. A plain CMake install
# puts them under the prefix; a pip build (scikit-build-core) puts them in the
# wheel under site-packages/ctrkit/, where `ctrkit --cmake-dir` finds them.
include(CMakePackageConfigHelpers)
if(SKBUILD)
  set(CTRKIT_INSTALL_LIBDIR ctrkit/lib)
  set(CTRKIT_INSTALL_INCLUDEDIR ctrkit/include)
else()
  set(CTRKIT_INSTALL_LIBDIR ${CMAKE_INSTALL_LIBDIR})
  set(CTRKIT_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR})
endif()
set(CTRKIT_INSTALL_CMAKEDIR ${CTRKIT_INSTALL_LIBDIR}/cmake/ctrkit)
install(TARGETS ctrkit EXPORT ctrkitTargets
        ARCHIVE DESTINATION ${CTRKIT_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CTRKIT_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CTRKIT_INSTALL_INCLUDEDIR})
install(DIRECTORY include/ctrkit DESTINATION ${CTRKIT_INSTALL_INCLUDEDIR})
install(EXPORT ctrkitTargets NAMESPACE ctrkit:: DESTINATION ${CTRKIT_INSTALL_CMAKEDIR})
# The built-in robot files (ctrkit_ROBOTS_DIR for C++ users): in a wheel they are
# the Python package's own (ctrkit/robots), elsewhere installed to share/ctrkit/robots.
if(SKBUILD)
  set(CTRKIT_ROBOTS_INSTALL_DIR ctrkit/robots)
else()
  set(CTRKIT_ROBOTS_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/ctrkit/robots)
  install(DIRECTORY python/ctrkit/robots/ DESTINATION ${CTRKIT_ROBOTS_INSTALL_DIR} FILES_MATCHING PATTERN "*.yaml")
endif()
configure_package_config_file(cmake/ctrkitConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/ctrkitConfig.cmake
  INSTALL_DESTINATION ${CTRKIT_INSTALL_CMAKEDIR}
  PATH_VARS CTRKIT_ROBOTS_INSTALL_DIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ctrkitConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ctrkitConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/ctrkitConfigVersion.cmake
        DESTINATION ${CTRKIT_INSTALL_CMAKEDIR})

if(CTRKIT_BUILD_PYTHON)
  add_subdirectory(python/bindings)
endif()

if(CTRKIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()

if(CTRKIT_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
