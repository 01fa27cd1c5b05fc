#!/usr/bin/env bash
# The C++ package without Python, as the README's C++ section builds it: the
# library alone (CMakePresets.json "release", build/release-cpp), installed with
# `cmake --install` into build/install, and examples/cpp_fk built and run
# against that install. Run from an activated virtual environment (Eigen and
# yaml-cpp come from its cmeel packages); .ci/run runs it after tools/run_tests.sh.
# Then src/tip_lanes.cpp compiled as a build for an AVX-512 CPU (-march=native on one)
# compiles it: once, without the per-level builds of the portable build (compile only;
# GCC 12 once crashed there).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${CTRKIT_JOBS:-2}
eigen_prefix=$(python -m cmeel cmake)
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
echo "== the library alone (preset release), installed into build/install"
cmake --preset release -DCTRKIT_BUILD_TESTS=OFF -DCMAKE_PREFIX_PATH="$eigen_prefix" "${launcher[@]}" >/dev/null
cmake --build build/release-cpp --parallel "$jobs"
rm -rf build/install build/example
cmake --install build/release-cpp --prefix build/install >/dev/null
echo "== examples/cpp_fk against build/install"
cmake -S examples/cpp_fk -B build/example -G Ninja "${launcher[@]}" \
  -DCMAKE_PREFIX_PATH="$PWD/build/install;$eigen_prefix" >/dev/null
cmake --build build/example
./build/example/cpp_fk
echo "== src/tip_lanes.cpp for an AVX-512 baseline (-march=x86-64-v4), compile only"
c++ -std=c++17 -O3 -DNDEBUG -march=x86-64-v4 -Wno-psabi -Iinclude -Isrc -isystem "$eigen_prefix/include/eigen3" \
  -c src/tip_lanes.cpp -o build/tip_lanes_x86-64-v4.o
