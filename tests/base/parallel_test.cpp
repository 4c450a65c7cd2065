// parallel_chunks (base/parallel.h): the chunks cover the range once, in whole grains, on at
// most the threads asked for, and an exception in one reaches the caller.
#include "base/parallel.h"

#include <catch2/catch.hpp>

#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

namespace polyopt {
namespace {

TEST_CASE("parallel_chunks covers the range once, in whole grains", "[parallel]") {
  for (std::size_t n : {0u, 1u, 7u, 8u, 9u, 1000u, 4097u}) {
    for (unsigned threads : {1u, 2u, 3u, 16u}) {
      INFO("n " << n << ", threads " << threads);
      std::mutex mutex;
      std::vector<std::pair<std::size_t, std::size_t>> chunks;
      std::set<std::thread::id> ids;
      parallel_chunks(n, threads, 8, 1, [&](std::size_t begin, std::size_t end) {
        std::lock_guard<std::mutex> lock(mutex);
        chunks.emplace_back(begin, end);
        ids.insert(std::this_thread::get_id());
      });
      std::vector<int> seen(n, 0);
      for (const auto& [begin, end] : chunks) {
        CHECK(begin < end);
        CHECK(begin % 8 == 0);
        if (end != n) CHECK(end % 8 == 0);
        for (std::size_t i = begin; i < end; ++i) ++seen[i];
      }
      for (std::size_t i = 0; i < n; ++i) CHECK(seen[i] == 1);
      CHECK(chunks.size() <= threads);
      CHECK(ids.size() <= threads);
    }
  }
}

TEST_CASE("parallel_chunks keeps small ranges on one thread and rethrows", "[parallel]") {
  std::size_t calls = 0;
  parallel_chunks(100, 4, 8, 1000, [&](std::size_t begin, std::size_t end) {
    ++calls;  // one chunk only: no data race
    CHECK(begin == 0);
    CHECK(end == 100);
  });
  CHECK(calls == 1);
  CHECK_THROWS_AS(parallel_chunks(64, 2, 8, 1,
                                  [](std::size_t begin, std::size_t) {
                                    if (begin > 0) throw std::runtime_error("second chunk");
                                  }),
                  std::runtime_error);
}

}  // namespace
}  // namespace polyopt
