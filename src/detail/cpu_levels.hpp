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

#include <string>
#include <vector>

namespace ctrkit::detail {

/// True when this CPU runs x86-64 level `level`: 3 (AVX2, FMA) or 4 (AVX-512); 0
/// (the baseline, or the one build where CTRKIT_X86_LEVELS is 0) on every CPU.
inline bool cpu_runs_x86_64_level(int level) {
  if (level <= 0) return true;
#if CTRKIT_X86_LEVELS
  __builtin_cpu_init();
  return level == 4 ? __builtin_cpu_supports("x86-64-v4") != 0 : level == 3 && __builtin_cpu_supports("x86-64-v3") != 0;
#else
  return false;
#endif
}

/// One build of a function: its name and the x86-64 level it needs (0: any CPU).
struct LevelBuild {
  const char* name;
  int level;
};

/// The builds of `builds` (best first, the last for any CPU) that this CPU runs.
inline std::vector<const char*> runnable_builds(const LevelBuild* builds, int count) {
  std::vector<const char*> out;
  for (int k = 0; k < count; ++k)
    if (cpu_runs_x86_64_level(builds[k].level)) out.push_back(builds[k].name);
  return out;
}

/// The index of the first of `builds` this CPU runs.
inline int best_build(const LevelBuild* builds, int count) {
  for (int k = 0; k < count; ++k)
    if (cpu_runs_x86_64_level(builds[k].level)) return k;
  return count - 1;
}

/// `index` set to the build named `name` when this CPU runs it; false (and
/// `index` as it was) otherwise.
inline bool choose_build(const LevelBuild* builds, int count, const std::string& name, int& index) {
  for (int k = 0; k < count; ++k)
    if (name == builds[k].name && cpu_runs_x86_64_level(builds[k].level)) {
      index = k;
      return true;
    }
  return false;
}

}  // namespace ctrkit::detail
