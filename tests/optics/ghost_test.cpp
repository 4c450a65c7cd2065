// Ghost paths (optics/ghost.h): the enumeration by hand for small lenses, the unfolded lens
// against the closed form of a plate's double reflection, and a compiled ghost against the exact
// tracer following the same reflections.
#include "optics/ghost.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "base/error.h"
#include "compile/compiler.h"
#include "compile/prescription.h"
#include "optics/tracer.h"
#include "surface_builder.h"

using namespace polyopt;
using polyopt::test::surface;

namespace {

std::vector<std::pair<int, int>> pairs(const Lens& lens) {
  std::vector<std::pair<int, int>> out;
  for (const GhostPath& p : ghost_paths(lens)) out.emplace_back(p.first, p.second);
  return out;
}

using Pairs = std::vector<std::pair<int, int>>;

}  // namespace

TEST_CASE("ghost paths: every pair j > i of interfaces, counted by hand", "[ghost]") {
  const OpticalMaterial crown = OpticalMaterial::constant(1.52), flint = OpticalMaterial::constant(1.67);
  Lens singlet;
  singlet.surfaces = {surface(50, 5, 10, crown), surface(-50, 40, 10)};
  CHECK(pairs(singlet) == Pairs{{1, 0}});

  // Cemented doublet: three interfaces, three ghosts (the cemented one reflects too).
  Lens cemented;
  cemented.surfaces = {surface(50, 5, 10, crown), surface(-30, 2, 10, flint), surface(-120, 40, 10)};
  CHECK(pairs(cemented) == Pairs{{1, 0}, {2, 0}, {2, 1}});

  // Air-spaced doublet behind a stop, with a dummy air-to-air surface: the stop and the dummy
  // reflect nothing; four interfaces, six ghosts.
  Lens spaced;
  Surface stop = surface(0, 3, 6);
  stop.stop = true;
  spaced.surfaces = {stop,
                     surface(50, 5, 10, crown),
                     surface(-50, 1, 10),
                     surface(0, 1, 10),
                     surface(-40, 3, 10, flint),
                     surface(200, 40, 10)};
  CHECK(pairs(spaced) == Pairs{{2, 1}, {4, 1}, {4, 2}, {5, 1}, {5, 2}, {5, 4}});

  // The Cooke triplet: six interfaces, 15 ghosts.
  const Lens cooke = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/cooke_triplet.json");
  CHECK(ghost_paths(cooke).size() == 15);

  Lens mirror = singlet;
  mirror.surfaces[1].reflect = true;
  CHECK_THROWS_WITH(ghost_paths(mirror), Catch::Contains("the lens has mirrors"));
  CHECK_THROWS_WITH(ghost_lens(singlet, GhostPath{0, 1}), Catch::Contains("ghost [0, 1] is not a two-reflection path"));
}

TEST_CASE("a plate's ghost: two internal reflections, three passes, by the closed form", "[ghost]") {
  // A plate of index n and thickness t: the ghost reflects off the back face, then off the front,
  // and leaves shifted by 2 t tan(theta') beside the direct ray, carrying T R R T of the two faces'
  // Fresnel powers and, with absorption, exp(-alpha 3 t / cos(theta')).
  const double n = 1.5, t = 8;
  const OpticalMaterial glass =
      OpticalMaterial::catalogue_glass("TEST", "ABSORBER", DispersionFormula::constant, {n}, 300, 2000, {{0.5, 1e-6}});
  Lens plate;
  plate.surfaces = {surface(0, t, 50, glass), surface(0, 30, 50)};
  const GhostPath path{1, 0};
  const Lens ghost = ghost_lens(plate, path);
  REQUIRE(ghost.surfaces.size() == 4);
  CHECK(ghost.surfaces[1].reflect);
  CHECK(ghost.surfaces[1].thickness == -t);
  CHECK(ghost.surfaces[2].reflect);
  CHECK(ghost.surfaces[2].thickness == t);

  const double alpha = glass.absorption_coefficient(500.0);
  for (const double angle : {0.0, 0.1, 0.3}) {
    const RayIn ray{1, 2, std::sin(angle), 0, 500};
    const TraceResult direct = trace_exact(plate, ray), g = trace_exact(ghost, ray);
    REQUIRE(g.valid());
    const double inside = std::asin(std::sin(angle) / n);
    const double cos_i = std::cos(angle), cos_t = std::cos(inside);
    const double rs = (cos_i - n * cos_t) / (cos_i + n * cos_t), rp = (n * cos_i - cos_t) / (n * cos_i + cos_t);
    const double R = 0.5 * (rs * rs + rp * rp);  // the same at both faces, from either side
    CAPTURE(angle);
    CHECK(g.x - direct.x == Approx(2 * t * std::tan(inside)).epsilon(1e-12).margin(1e-12));
    CHECK(g.dx == Approx(direct.dx).margin(1e-14));
    // Each face: s and p transmit 1 - r^2 each, R reflects; the ghost keeps T R R T per polarisation
    // only for polarised light; unpolarised, the tracer takes the mean at every face.
    const double T = 1 - R;
    CHECK(g.transmittance == Approx(T * R * R * T * std::exp(-alpha * 3 * t / cos_t)).epsilon(1e-12));
  }
}

TEST_CASE("a compiled ghost of the Cooke triplet agrees with the exact tracer on its path", "[ghost][compile]") {
  const Lens lens = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/cooke_triplet.json");
  const auto paths = ghost_paths(lens);
  for (const GhostPath& path : {paths.front(), paths.back()}) {
    const Lens ghost = ghost_lens(lens, path);
    CompileOptions o;
    o.degree = 7;
    const CompiledLens c = compile_lens(ghost, o);
    for (const RayIn& ray :
         {RayIn{0.5, 0.3, 0.01, 0, lens.wavelength_nm}, RayIn{-1, 0.5, 0, 0.02, lens.wavelength_nm}}) {
      const TraceResult exact = trace_exact(ghost, ray), p = evaluate_compiled(c, ray);
      CAPTURE(path.first, path.second, ray.x, ray.y, exact.x, p.x, exact.transmittance, p.transmittance);
      REQUIRE(exact.valid());
      REQUIRE(p.valid());
      CHECK(std::hypot(p.x - exact.x, p.y - exact.y) < 1e-3 * (1 + std::hypot(exact.x, exact.y)));
      CHECK(std::abs(p.transmittance - exact.transmittance) < 1e-3 * exact.transmittance);
      CHECK(exact.transmittance < 0.01);  // two reflections: a faint image
    }
  }
}
