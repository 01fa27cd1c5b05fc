add_executable(bench_kinematics bench_kinematics.cpp)
target_include_directories(bench_kinematics PRIVATE ${PROJECT_SOURCE_DIR}/tests/cpp)
target_link_libraries(bench_kinematics PRIVATE ctrkit)
