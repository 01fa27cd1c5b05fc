// Functions compiled for several x86-64 micro-architecture levels in one file
// (target attributes) and chosen at run time by what the CPU runs: the SIMD lanes
// (tip_lanes.cpp) and the fitted model's inner kernel (tip_model.cpp). Chosen on
// first use in a function-local static, never by a loader's resolver (an ifunc),
// which ThreadSanitizer's runtime is not up for. Off x86-64 Linux with GCC, or in a
// build for AVX-512 already (-march=native on such a CPU), each is compiled once.
#pragma once

#if defined(__x86_64__) && defined(__linux__) && defined(__GNUC__) && !defined(__clang__) && !defined(__AVX512F__)
#define CTRKIT_X86_LEVELS 1
#define CTRKIT_TARGET_X86_64_V4 __attribute__((target("arch=x86-64-v4")))
#define CTRKIT_TARGET_X86_64_V3 __attribute__((target("arch=x86-64-v3")))
#else
#define CTRKIT_X86_LEVELS 0
#endif

namespace ctrkit::detail {

#if CTRKIT_X86_LEVELS
/// True when this CPU runs x86-64 level 3 (AVX2, FMA) or 4 (AVX-512).
inline bool cpu_runs_x86_64_level(int level) {
  __builtin_cpu_init();
  return level == 4 ? __builtin_cpu_supports("x86-64-v4") != 0 : level == 3 ? __builtin_cpu_supports("x86-64-v3") != 0 : level <= 1;
}
#endif

}  // namespace ctrkit::detail
