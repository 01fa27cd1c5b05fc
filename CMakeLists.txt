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

add_library(ctrkit
  src/robot.cpp
  src/segments.cpp
  src/tip_ivp.cpp
  src/forward_kinematics.cpp
  src/loaded_kinematics.cpp
  src/shape.cpp
  src/tip_grid.cpp
  src/json.cpp
  src/robot_json.cpp
  src/tip_model.cpp
  src/model_file.cpp
  src/inverse_kinematics.cpp
  src/control/pid.cpp
  src/control/telemetry.cpp
  src/control/trajectory.cpp
  src/control/safety.cpp
  src/control/cycle_ik.cpp
  src/control/simulated_plant.cpp
  src/control/external_plant.cpp
  src/control/cycle.cpp
  src/control/realtime_thread.cpp
  src/control/control_loop.cpp
  src/udp_master.cpp
)
find_package(Threads REQUIRED)
target_link_libraries(ctrkit PUBLIC Threads::Threads)
add_library(ctrkit::ctrkit ALIAS ctrkit)
target_include_directories(ctrkit PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ctrkit PUBLIC Eigen3::Eigen)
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
configure_package_config_file(cmake/ctrkitConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/ctrkitConfig.cmake
  INSTALL_DESTINATION ${CTRKIT_INSTALL_CMAKEDIR})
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
