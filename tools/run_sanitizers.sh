#!/usr/bin/env bash
# The C++ tests under the sanitizers (.ci/run runs it after tools/run_tests.sh; run it
# from an activated virtual environment):
#   AddressSanitizer + UndefinedBehaviorSanitizer: every C++ test, the fuzz tests
#     of the model file, the robot checks and the packet decoders among them;
#   ThreadSanitizer: the mailbox, telemetry-ring and loop stress tests.
# Built at -O1 with line tables only (-g1: stack traces with file:line, a faster
# build) in their own build trees (CMakePresets.json: build/asan, build/tsan), with ccache when
# present; any report fails the run, and so does a test that did not run (0 skips).
# CTRKIT_SANITIZERS=0 skips it; =asan or =tsan runs one half. Prints how long each
# half took (docs/performance.md, "CI").
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${CTRKIT_SANITIZERS:-1}" == 0 ]]; then
  echo "== sanitizers: skipped (CTRKIT_SANITIZERS=0)"
  exit 0
fi
which=${CTRKIT_SANITIZERS:-all}  # all, asan or tsan
jobs=${CTRKIT_JOBS:-2}
eigen_prefix=$(python -m cmeel cmake 2>/dev/null)
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  export CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime  # the tests' precompiled header
fi

configure() {  # preset (CMakePresets.json: asan, tsan)
  cmake --preset "$1" -DCMAKE_PREFIX_PATH="$eigen_prefix" -DPython_EXECUTABLE="$(command -v python)" \
    "${launcher[@]}" >/dev/null
}

case "$which" in all|asan|tsan) ;; *) echo "CTRKIT_SANITIZERS must be 0, all, asan or tsan, got '$which'" >&2; exit 2;; esac
elapsed() { echo "$(( $(date +%s) - $1 )) s"; }

if [[ "$which" != tsan ]]; then
  echo "== every C++ test under AddressSanitizer + UndefinedBehaviorSanitizer (-O1)"
  t0=$(date +%s)
  configure asan
  cmake --build build/asan --parallel "$jobs"
  t1=$(date +%s)
  log=build/asan/ctest.log
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir build/asan --output-on-failure --parallel "$jobs" --timeout 900 | tee "$log"
  # Every test ran: a skipped one (a missing locale, say) is reported as a failure here.
  # ctest's own markers only: a test's name may contain "Skipped".
  if grep -qE '\*\*\*(Skipped|Not Run)|  Skipped +[0-9.]+ sec' "$log"; then
    echo "sanitizers: some C++ tests did not run under ASan+UBSan (see above)" >&2
    exit 1
  fi
  echo "ASan+UBSan: build $((t1 - t0)) s, tests $(elapsed "$t1")"
fi
if [[ "$which" == asan ]]; then echo "sanitizers: clean"; exit 0; fi

echo "== mailbox, ring and loop stress tests under ThreadSanitizer (-O1)"
t0=$(date +%s)
tsan_tests=(control_mailbox_test control_telemetry_test control_control_loop_test control_udp_master_test batch_test)
configure tsan
cmake --build build/tsan --parallel "$jobs" --target "${tsan_tests[@]}"
for t in "${tsan_tests[@]}"; do
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 "build/tsan/tests/cpp/$t" --gtest_brief=1
done
echo "TSan: $(elapsed "$t0") (build and tests)"
echo "sanitizers: clean"
