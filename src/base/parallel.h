// Work split across threads: a range of items cut into one contiguous chunk per thread, each
// chunk a multiple of a grain (the CPU evaluator's block of rays), the calling thread taking the
// first. Items are independent, so the result does not depend on the number of threads.
#pragma once

#include <algorithm>
#include <cstddef>
#include <ctime>
#include <exception>
#include <thread>
#include <vector>

namespace polyopt {

/// The number of threads "all cores" means here: std::thread::hardware_concurrency(), at
/// least 1 (it may report 0 when it cannot tell).
inline unsigned hardware_threads() { return std::max(1u, std::thread::hardware_concurrency()); }

/// The CPU time this thread has run (s): timings by it do not count the time another process on
/// the machine took the core.
inline double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// Calls chunk(begin, end) for consecutive ranges covering [0, n), at most `threads` of them at
/// once on as many threads; every range but the last holds a multiple of `grain` items, and no
/// thread gets fewer than `min_items` (so small ranges stay on the calling thread). An exception
/// thrown by a chunk is rethrown here after all threads have finished.
template <class Chunk>
void parallel_chunks(std::size_t n, unsigned threads, std::size_t grain, std::size_t min_items, const Chunk& chunk) {
  grain = std::max<std::size_t>(grain, 1);
  const std::size_t most = std::max<std::size_t>(1, n / std::max(min_items, grain));
  const std::size_t count = std::max<std::size_t>(1, std::min<std::size_t>(threads, most));
  // Items per chunk, rounded up to whole grains.
  const std::size_t grains = (n + grain - 1) / grain;
  const std::size_t per = (grains + count - 1) / count * grain;
  std::vector<std::thread> workers;
  std::vector<std::exception_ptr> errors(count);
  auto run = [&](std::size_t k) {
    const std::size_t begin = std::min(n, k * per), end = std::min(n, begin + per);
    try {
      if (begin < end) chunk(begin, end);
    } catch (...) {
      errors[k] = std::current_exception();
    }
  };
  for (std::size_t k = 1; k < count; ++k) workers.emplace_back(run, k);
  run(0);
  for (std::thread& w : workers) w.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace polyopt
