find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per source file under test, mirroring src/.
foreach(name robot small_qp levenberg_marquardt exact_ik task_reach segments torsion_rhs lie_group tip_ivp forward_kinematics stability loaded_kinematics shape allocation
             tip_grid tip_model model_file inverse_kinematics
             number_text file_input sha256 json_input yaml_input robot_json robot_file
             scene_file anatomy clearance batch ik_batch)
  add_executable(${name}_test ${name}_test.cpp)
  target_link_libraries(${name}_test PRIVATE ctrkit GTest::gtest GTest::gtest_main)
  # The library's internal headers (src/) are tested too; the shipped robot files are read.
  target_include_directories(${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${name}_test PRIVATE CTRKIT_ROBOTS_DIR="${CTRKIT_ROBOTS_DIR}")
  gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 60)
endforeach()
# The internal readers include yaml-cpp and nlohmann/json headers.
foreach(name yaml_input json_input)
  target_link_libraries(${name}_test PRIVATE ${CTRKIT_YAML_CPP} ctrkit_nlohmann_json)
endforeach()

# The control core, mirroring src/control/ (fakes.hpp: an IK and a plant set by the test).
foreach(name mailbox telemetry trajectory safety cycle control_loop external_plant actuator_protocol
             pid simulated_plant cycle_ik realtime_thread cycle_lost_plant
             teleop_protocol udp_master plant_file command_follower plant_checks loop_settings udp_socket)
  add_executable(control_${name}_test control/${name}_test.cpp)
  target_link_libraries(control_${name}_test PRIVATE ctrkit GTest::gtest GTest::gtest_main)
  target_include_directories(control_${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(control_${name}_test PRIVATE CTRKIT_ROBOTS_DIR="${CTRKIT_ROBOTS_DIR}")
  gtest_discover_tests(control_${name}_test DISCOVERY_TIMEOUT 60)
endforeach()

# The plant's tip load (src/control/tip_load.cpp) and the cycle under it; the cycle
# inside an anatomy.
foreach(name tip_load contact_cycle anatomy_cycle)
  add_executable(control_${name}_test control/${name}_test.cpp)
  target_link_libraries(control_${name}_test PRIVATE ctrkit GTest::gtest GTest::gtest_main)
  target_compile_definitions(control_${name}_test PRIVATE CTRKIT_ROBOTS_DIR="${CTRKIT_ROBOTS_DIR}")
  gtest_discover_tests(control_${name}_test DISCOVERY_TIMEOUT 60)
endforeach()
