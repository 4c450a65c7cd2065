// The CPU evaluator on several threads (BatchEvaluator::evaluate with a thread count): the same
// bits as on one, for any number of threads and rays, blocked and invalid rays included.
#include "compile/evaluator.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "compile/prescription.h"

namespace polyopt {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST_CASE("evaluator: every thread count gives the same results as one thread", "[evaluator]") {
  const Lens lens = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/double_gauss_50mm.json");
  CompileOptions o;
  o.degree = 5;
  const BatchEvaluator evaluator(compile_lens(lens, o));
  // Rays over the front element and beyond its rim (so that some are blocked), and an invalid one.
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> position(-30, 30), direction(-0.3, 0.3);
  std::vector<RayIn> rays(20011);
  for (RayIn& r : rays) {
    r.x = position(rng);
    r.y = position(rng);
    r.dx = direction(rng);
    r.dy = direction(rng);
  }
  rays[5].x = NAN;
  std::vector<TraceResult> one(rays.size());
  evaluator.evaluate(rays.data(), rays.size(), one.data(), 1);
  std::size_t passed = 0, blocked = 0;
  for (const TraceResult& r : one) (r.valid() ? passed : blocked) += 1;
  REQUIRE(passed > 100);
  REQUIRE(blocked > 100);
  CHECK(one[5].reason == BlockReason::invalid_ray);
  for (unsigned threads : {0u, 2u, 3u, 7u}) {
    for (std::size_t n : {rays.size(), std::size_t(4099), std::size_t(9)}) {
      INFO(threads << " threads, " << n << " rays");
      std::vector<TraceResult> many(n);
      evaluator.evaluate(rays.data(), n, many.data(), threads);
      std::size_t differ = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const TraceResult &a = one[i], &b = many[i];
        differ += !(a.reason == b.reason && a.surface == b.surface && same_bits(a.x, b.x) && same_bits(a.y, b.y) &&
                    same_bits(a.dx, b.dx) && same_bits(a.dy, b.dy) && same_bits(a.transmittance, b.transmittance));
      }
      CHECK(differ == 0);
    }
  }
}

}  // namespace
}  // namespace polyopt
