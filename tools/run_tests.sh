#!/usr/bin/env bash
# The whole test suite, as the README gives it. On a fresh machine it sets up
# what it needs by itself:
#   - system packages: a C++ compiler, GoogleTest, Chromium (the browser test) and
#     python3-venv, installed with apt-get when run as root, else one line saying
#     what to install;
#   - a virtual environment (.venv) when not run from one;
#   - ctrkit with its test and docs extras (pip install ".[test,docs]").
# Then: the C++ tests (GoogleTest, ctest), the C++ package both ways (a CMake
# install, and the wheel's through `ctrkit --cmake-dir`, the README's C++ steps)
# with examples/cpp_fk built against it, the Python tests (pytest) and the API
# reference (tools/build_docs.sh, so a broken docstring fails the run). The
# C++ tests also run under the sanitizers (tools/run_sanitizers.sh): every C++
# test under ASan+UBSan (0 skips), the mailbox, ring and loop stress tests under
# ThreadSanitizer (docs/performance.md "Sanitizers"). CTRKIT_SANITIZERS=asan or
# =tsan runs one half, =0 none.
# CTRKIT_JOBS (default 2) sets the build parallelism.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${CTRKIT_JOBS:-2}
say() { echo "== $*"; }
fail() { echo "tools/run_tests.sh: $*" >&2; exit 1; }

# --- system packages ------------------------------------------------------------
have_gtest() {
  [ -f /usr/include/gtest/gtest.h ] || [ -f /usr/local/include/gtest/gtest.h ] ||
    ls /usr/lib/*/cmake/GTest/GTestConfig.cmake /usr/lib/cmake/GTest/GTestConfig.cmake >/dev/null 2>&1
}
have_venv() { python3 -c "import ensurepip, venv" >/dev/null 2>&1; }
missing=()
command -v c++ >/dev/null 2>&1 || missing+=(g++)
have_gtest || missing+=(libgtest-dev)
command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || missing+=(chromium)
[ -n "${VIRTUAL_ENV:-}" ] || have_venv || missing+=(python3-venv)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    say "apt-get install ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    fail "missing system packages: install them with: sudo apt-get install ${missing[*]}"
  fi
fi

# --- the Python environment -----------------------------------------------------
if [ -z "${VIRTUAL_ENV:-}" ]; then
  if [ ! -x .venv/bin/python ]; then
    say "python3 -m venv .venv"
    python3 -m venv .venv
  fi
  # shellcheck disable=SC1091
  . .venv/bin/activate
  python -m pip install --quiet --upgrade pip
fi
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  export CMAKE_ARGS="${CMAKE_ARGS:-} -DCMAKE_CXX_COMPILER_LAUNCHER=ccache"
fi

say "pip install .[test,docs]"
python -m pip install --quiet ".[test,docs]"
eigen_prefix=$(python -m cmeel cmake)

# --- C++ ------------------------------------------------------------------------
say "C++ tests"
cmake -S . -B build/tests -G Ninja -DCTRKIT_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$eigen_prefix" -DPython_EXECUTABLE="$(command -v python)" "${launcher[@]}" >/dev/null
cmake --build build/tests --parallel "$jobs"
ctest --test-dir build/tests --output-on-failure --parallel "$jobs"

say "C++ tests under ASan+UBSan, stress tests under TSan (tools/run_sanitizers.sh)"
CTRKIT_SANITIZERS=${CTRKIT_SANITIZERS:-all} tools/run_sanitizers.sh

say "C++ package from a CMake install: examples/cpp_fk against it"
rm -rf build/install build/example build/example-wheel
cmake --install build/tests --prefix build/install >/dev/null
cmake -S examples/cpp_fk -B build/example -G Ninja "${launcher[@]}" \
  -DCMAKE_PREFIX_PATH="$PWD/build/install;$eigen_prefix" >/dev/null
cmake --build build/example
./build/example/cpp_fk

say "C++ package from the wheel (the README's C++ steps): examples/cpp_fk against \$(ctrkit --cmake-dir)"
cmake -S examples/cpp_fk -B build/example-wheel -G Ninja "${launcher[@]}" \
  -DCMAKE_PREFIX_PATH="$(ctrkit --cmake-dir);$(python -m cmeel cmake)" >/dev/null
cmake --build build/example-wheel
./build/example-wheel/cpp_fk >/dev/null

# --- Python ---------------------------------------------------------------------
say "Python tests (with the C++ example, for the model-file round trip)"
CTRKIT_CPP_EXAMPLE="$PWD/build/example/cpp_fk" python -m pytest -q

# --- API reference ----------------------------------------------------------------
say "API reference (tools/build_docs.sh: Sphinx, warnings are errors)"
tools/build_docs.sh
