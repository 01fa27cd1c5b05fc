find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per source file under test, mirroring src/.
foreach(name robot segments torsion_rhs lie_group tip_ivp forward_kinematics loaded_kinematics shape allocation
             json robot_json tip_grid tip_model model_file inverse_kinematics teleop_protocol udp_master)
  add_executable(${name}_test ${name}_test.cpp)
  target_link_libraries(${name}_test PRIVATE ctrkit GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 60)
endforeach()

# The control core, mirroring src/control/ (fakes.hpp: an IK and a plant set by the test).
foreach(name mailbox telemetry trajectory safety cycle control_loop external_plant actuator_protocol)
  add_executable(control_${name}_test control/${name}_test.cpp)
  target_link_libraries(control_${name}_test PRIVATE ctrkit GTest::gtest GTest::gtest_main)
  gtest_discover_tests(control_${name}_test DISCOVERY_TIMEOUT 60)
endforeach()
