# A controller-side program using ctrkit without Python:
#   cmake -S examples/cpp_fk -B build/example -DCMAKE_PREFIX_PATH="<ctrkit prefix>;<Eigen and yaml-cpp prefix>"
cmake_minimum_required(VERSION 3.18)
project(ctrkit_example_fk LANGUAGES CXX)
find_package(ctrkit 0.1 REQUIRED)
add_executable(cpp_fk main.cpp)
target_link_libraries(cpp_fk PRIVATE ctrkit::ctrkit)
# The robot files installed with ctrkit (dupont2010.yaml is the default robot).
target_compile_definitions(cpp_fk PRIVATE CTRKIT_ROBOTS_DIR="${ctrkit_ROBOTS_DIR}")
