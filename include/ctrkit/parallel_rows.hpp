// Rows of independent work over threads: contiguous chunks, one per thread, each
// with its own solver, so a row's result does not depend on the thread count. The
// batches (batch.hpp, tip_grid.hpp) and the anatomy's distance grid share it; it
// needs no solver, so those who split work include only this.
#pragma once

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace ctrkit {

/// Rows below which a batch stays in the calling thread: starting a thread costs
/// about as much as a few dozen FK solves.
inline constexpr std::size_t kMinRowsPerThread = 64;

/// Threads a batch of `rows` uses: `requested` > 0 as given, <= 0 one per hardware
/// thread; at most one per `min_rows` rows (kMinRowsPerThread for solver rows; 1
/// where a row is itself a large piece of work, e.g. a plane of a distance grid),
/// at least 1.
inline int batch_threads(int requested, std::size_t rows, std::size_t min_rows = kMinRowsPerThread) {
  int t = requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const std::size_t most = std::max<std::size_t>(1, rows / std::max<std::size_t>(min_rows, 1));
  return static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(t), most));
}

/// Calls body(begin, end) on contiguous chunks that cover [0, rows) once, each in
/// its own thread (the caller runs the first chunk; batch_threads(threads, rows,
/// min_rows) chunks). Each chunk must write only
/// its own rows and make its own solver. The first exception a chunk throws is
/// rethrown here once every chunk has finished.
template <class Body>
void parallel_rows(std::size_t rows, int threads, Body&& body, std::size_t min_rows = kMinRowsPerThread) {
  const int t = batch_threads(threads, rows, min_rows);
  if (t <= 1) {
    body(std::size_t{0}, rows);
    return;
  }
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(t));
  auto run = [&](int k) {
    const std::size_t begin = rows * static_cast<std::size_t>(k) / static_cast<std::size_t>(t);
    const std::size_t end = rows * static_cast<std::size_t>(k + 1) / static_cast<std::size_t>(t);
    try {
      body(begin, end);
    } catch (...) {
      errors[static_cast<std::size_t>(k)] = std::current_exception();
    }
  };
  std::vector<std::thread> workers;
  int started = 1;
  try {
    workers.reserve(static_cast<std::size_t>(t - 1));
    for (; started < t; ++started) workers.emplace_back(run, started);
  } catch (...) {
    // No more threads to be had (a resource limit): the caller takes the rest.
  }
  for (int k = started; k < t; ++k) run(k);
  run(0);
  for (std::thread& w : workers) w.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace ctrkit
