foreach(name bench_kinematics bench_tip_accuracy bench_model bench_trajectory bench_loads bench_stability bench_exact_ik bench_clearance bench_cold_fk bench_scaling)
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp)
  target_link_libraries(${name} PRIVATE ctrkit)
  target_compile_definitions(${name} PRIVATE CTRKIT_ROBOTS_DIR="${CTRKIT_ROBOTS_DIR}"
                             CTRKIT_TEST_ROBOTS_DIR="${PROJECT_SOURCE_DIR}/tests/robots")
endforeach()
