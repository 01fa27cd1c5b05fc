find_package(GTest REQUIRED)
include(GoogleTest)

# Compiling the tests is most of the README's test command: 56 files, each parsing
# GoogleTest and Eigen and instantiating Eigen's templates. So the tests share one
# precompiled header (GoogleTest, Eigen, the standard library), and their own code is
# compiled at -O1 (about 40 % less compile time than -O3): the code under test is
# libctrkit, built at the project's optimisation; a test's own loops are short.
set(CTRKIT_TEST_PCH_OWNER "")
function(ctrkit_add_test target source)
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE ctrkit GTest::gtest GTest::gtest_main)
  # The library's internal headers (src/) are tested too; the shipped robot files are read.
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${target} PRIVATE CTRKIT_ROBOTS_DIR="${CTRKIT_ROBOTS_DIR}")
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo)$")
    target_compile_options(${target} PRIVATE -O1)
  endif()
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -fpch-preprocess)  # lets ccache hash a PCH build
  endif()
  if(CTRKIT_TEST_PCH_OWNER STREQUAL "")
    target_precompile_headers(${target} PRIVATE
      <gtest/gtest.h> <Eigen/Dense> <algorithm> <cmath> <string> <vector>)
    set(CTRKIT_TEST_PCH_OWNER ${target} PARENT_SCOPE)
  else()
    target_precompile_headers(${target} REUSE_FROM ${CTRKIT_TEST_PCH_OWNER})
  endif()
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60)
endfunction()

# One executable per source file under test, mirroring src/.
foreach(name robot small_qp levenberg_marquardt exact_ik task_reach segments torsion_rhs lie_group tip_ivp forward_kinematics stability loaded_kinematics shape allocation
             tip_grid tip_lanes tip_model model_file inverse_kinematics
             number_text file_input sha256 json_input yaml_input robot_json robot_file
             scene_file anatomy clearance batch ik_batch)
  ctrkit_add_test(${name}_test ${name}_test.cpp)
endforeach()
# The internal readers include yaml-cpp and nlohmann/json headers.
foreach(name yaml_input json_input)
  target_link_libraries(${name}_test PRIVATE ${CTRKIT_YAML_CPP} ctrkit_nlohmann_json)
endforeach()

# The control core, mirroring src/control/ (fakes.hpp: an IK and a plant set by the test;
# tip_load: the plant's tip load; contact_cycle, anatomy_cycle: the cycle under a load
# and inside an anatomy).
foreach(name mailbox telemetry trajectory safety cycle control_loop external_plant actuator_protocol
             pid simulated_plant cycle_ik realtime_thread cycle_lost_plant
             teleop_protocol udp_master plant_file command_follower plant_checks loop_settings udp_socket
             tip_load contact_cycle anatomy_cycle)
  ctrkit_add_test(control_${name}_test control/${name}_test.cpp)
endforeach()
