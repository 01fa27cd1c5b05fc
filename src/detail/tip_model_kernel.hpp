// The builds of the fitted model's inner kernel (tip_model.cpp: the contraction
// of a block of coefficients with an angle's Fourier basis), for the tests, which
// evaluate models in each build the CPU runs.
#pragma once

#include <string>
#include <vector>

namespace ctrkit::detail {

/// The builds this CPU runs, best first: "x86-64-v3", "baseline" (x86-64 Linux
/// with GCC), or "portable" (the one build of another compiler or target, or of
/// -march with AVX-512).
std::vector<const char*> model_kernel_variants();
/// The build evaluations use: the best, unless use_model_kernel chose another.
const char* model_kernel();
/// Makes later evaluations use `name` (one of model_kernel_variants()); false if it
/// is not one. Call it from one thread while no evaluation runs.
bool use_model_kernel(const std::string& name);

}  // namespace ctrkit::detail
