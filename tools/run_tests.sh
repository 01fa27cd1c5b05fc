#!/usr/bin/env bash
# The whole test suite, as the README gives it. On a fresh machine it sets up
# what it needs by itself:
#   - system packages: a C++ compiler, GoogleTest, ccache, Chromium (the browser
#     test) and python3-venv, installed with apt-get when run as root, else one
#     line saying what to install;
#   - a virtual environment (.venv) when not run from one, with ctrkit's build
#     requirements.
# The C++ is compiled once: the wheel is built in one CMake folder (build/release)
# with the C++ tests in it, then installed with its test and docs extras, and the
# same wheel is what the clean-install test puts in a fresh venv. Then: the C++
# tests (ctest), the C++ package of the wheel (through `ctrkit --cmake-dir`, the
# README's C++ steps) with examples/cpp_fk built against it, the Python tests (pytest-xdist: one worker a core for the compute-bound tests, niced, and
# two more for the tests marked realtime, one group each, one test after another: they sleep
# most of the time; tests/python/conftest.py) and the API
# reference (tools/build_docs.sh, so a broken docstring fails the run).
# The C++ package without Python (tools/check_cmake_install.sh) and the sanitizer
# builds (tools/run_sanitizers.sh) are stages of their own, which .ci/run runs
# after this. CTRKIT_JOBS sets the build's parallelism (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${CTRKIT_JOBS:-2}
t_start=$(date +%s)
say() { echo "== $* ($(( $(date +%s) - t_start )) s)"; }
fail() { echo "tools/run_tests.sh: $*" >&2; exit 1; }

have_gtest() {
  [ -f /usr/include/gtest/gtest.h ] || [ -f /usr/local/include/gtest/gtest.h ] ||
    ls /usr/lib/*/cmake/GTest/GTestConfig.cmake /usr/lib/cmake/GTest/GTestConfig.cmake >/dev/null 2>&1
}
have_venv() { python3 -c "import ensurepip, venv" >/dev/null 2>&1; }
missing=()
command -v c++ >/dev/null 2>&1 || missing+=(g++)
have_gtest || missing+=(libgtest-dev)
command -v ccache >/dev/null 2>&1 || missing+=(ccache)
command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || missing+=(chromium)
[ -n "${VIRTUAL_ENV:-}" ] || have_venv || missing+=(python3-venv)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    say "apt-get install ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  elif [ "${missing[*]}" != ccache ]; then  # ccache only speeds up reruns
    fail "missing system packages: install them with: sudo apt-get install ${missing[*]}"
  fi
fi

if [ -z "${VIRTUAL_ENV:-}" ]; then
  if [ ! -x .venv/bin/python ]; then
    say "python3 -m venv .venv"
    python3 -m venv .venv
  fi
  . .venv/bin/activate
  python -m pip install --quiet --upgrade pip
fi
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  export CMAKE_ARGS="${CMAKE_ARGS:-} -DCMAKE_CXX_COMPILER_LAUNCHER=ccache"
  # The C++ tests share a precompiled header: ccache caches them only with these.
  export CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
fi
export CMAKE_BUILD_PARALLEL_LEVEL=$jobs

# The strings of the list KEY in pyproject.toml's [SECTION], one a line (no TOML parser
# before Python 3.11): the list is quoted strings, commas and space, which may span lines
# and hold brackets (dask[distributed]).
pyproject_list() {
  python - "$1" "$2" <<'PY'
import re, sys
section, key = sys.argv[1:]
text = re.sub(r"#[^\n]*", "", open("pyproject.toml").read())
body = text.split("[" + section + "]\n", 1)[1].split("\n[", 1)[0]
items = re.search(r"^" + re.escape(key) + r'\s*=\s*\[((?:\s|,|"[^"]*")*)\]', body, re.M).group(1)
print("\n".join(re.findall(r'"([^"]+)"', items)))
PY
}

say "the build requirements (pyproject.toml), for a build folder that is kept between runs"
mapfile -t requires < <(pyproject_list build-system requires)
python -m pip install --quiet "${requires[@]}" cmake ninja

# ctrkit's run-time, test and docs dependencies are downloaded and installed while the C++
# compiles (on a fresh machine that is 40 s of mostly waiting on the network).
mapfile -t deps < <(pyproject_list project dependencies
                    pyproject_list project.optional-dependencies test
                    pyproject_list project.optional-dependencies docs)
mkdir -p build
python -m pip install --quiet "${deps[@]}" > build/dependencies.log 2>&1 &
deps_pid=$!

say "the wheel, with the C++ tests, in build/release (the one C++ build)"
rm -rf build/dist
python -m pip wheel --quiet --no-deps --no-build-isolation -w build/dist . \
  -Cbuild-dir=build/release -Ccmake.define.CTRKIT_BUILD_TESTS=ON
wheel=$(ls build/dist/ctrkit-*.whl)
wait "$deps_pid" || { cat build/dependencies.log >&2; fail "installing ctrkit's dependencies failed (above)"; }
python -m pip install --quiet --force-reinstall --no-deps "$wheel"
python -m pip install --quiet "$wheel[test,docs]"
eigen_prefix=$(python -m cmeel cmake)

say "C++ tests"
ctest --test-dir build/release --output-on-failure --parallel "$jobs"

rm -rf build/example-wheel
say "C++ package from the wheel (the README's C++ steps): examples/cpp_fk against \$(ctrkit --cmake-dir)"
cmake -S examples/cpp_fk -B build/example-wheel -G Ninja "${launcher[@]}" \
  -DCMAKE_PREFIX_PATH="$(ctrkit --cmake-dir);$eigen_prefix" >/dev/null
cmake --build build/example-wheel
./build/example-wheel/cpp_fk

say "Python tests (with the C++ example for the model-file round trip, the wheel for the clean install)"
CTRKIT_CPP_EXAMPLE="$PWD/build/example-wheel/cpp_fk" CTRKIT_WHEEL="$PWD/$wheel" python -m pytest -q -n $((jobs + 2)) --dist loadgroup

say "API reference (tools/build_docs.sh: Sphinx, warnings are errors)"
tools/build_docs.sh
say "done"
