# A controller-side program using ctrkit without Python:
#   cmake -S examples/cpp_fk -B build/example -DCMAKE_PREFIX_PATH="<ctrkit prefix>;<Eigen prefix>"
cmake_minimum_required(VERSION 3.18)
project(ctrkit_example_fk LANGUAGES CXX)
find_package(ctrkit 0.1 REQUIRED)
add_executable(cpp_fk main.cpp)
target_link_libraries(cpp_fk PRIVATE ctrkit::ctrkit)
