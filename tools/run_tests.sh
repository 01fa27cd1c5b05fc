#!/usr/bin/env bash
# The whole test suite, as the README gives it: run from an activated virtual
# environment. Installs ctrkit with its test extras, builds and runs the C++ tests
# (GoogleTest, ctest), installs the C++ library and builds the C++ example against
# it with find_package(ctrkit), then runs the Python tests (pytest).
# Needs GoogleTest (Debian/Ubuntu: apt-get install libgtest-dev).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${CTRKIT_JOBS:-2}

echo "== pip install .[test]"
python -m pip install --quiet ".[test]"
eigen_prefix=$(python -m cmeel cmake 2>/dev/null)

echo "== C++ tests"
cmake -S . -B build/tests -G Ninja -DCTRKIT_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$eigen_prefix" -DPython_EXECUTABLE="$(command -v python)" >/dev/null
cmake --build build/tests --parallel "$jobs"
ctest --test-dir build/tests --output-on-failure --parallel "$jobs"

echo "== C++ package: install, then build examples/cpp_fk against it"
rm -rf build/install build/example
cmake --install build/tests --prefix build/install >/dev/null
cmake -S examples/cpp_fk -B build/example -G Ninja \
  -DCMAKE_PREFIX_PATH="$PWD/build/install;$eigen_prefix" >/dev/null
cmake --build build/example
./build/example/cpp_fk

echo "== Python tests (with the C++ example, for the model-file round trip)"
CTRKIT_CPP_EXAMPLE="$PWD/build/example/cpp_fk" python -m pytest -q
