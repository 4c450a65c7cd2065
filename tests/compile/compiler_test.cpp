// The compile pipeline against the exact tracer: convergence with the degree, the wavelength
// variable, reverse tracing, the modulation polynomial and the aperture tests.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "base/error.h"
#include "compile/compiler.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "compile/ray_set.h"

using namespace polyopt;

namespace {
Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }
}  // namespace

TEST_CASE("the compiled lens converges to the exact tracer as the degree grows", "[compile]") {
  const Lens lens = lens_file("cooke_triplet.json");
  const RayIn ray{3, -2, 0.05, 0.03, lens.wavelength_nm};
  const TraceResult exact = trace_exact(lens, ray);
  REQUIRE(exact.valid());
  double previous = INFINITY;
  for (int d : {1, 3, 5, 7, 9}) {
    CompileOptions o;
    o.degree = d;
    const TraceResult p = evaluate_compiled(compile_lens(lens, o), ray);
    REQUIRE(p.valid());
    const double error = std::hypot(p.x - exact.x, p.y - exact.y);
    CAPTURE(d, error);
    CHECK(error < previous);
    previous = error;
    // The modulation polynomial is the Fresnel product of the exact tracer.
    if (d >= 5) CHECK(std::abs(p.transmittance - exact.transmittance) < 1e-3);
  }
  CHECK(previous < 1e-5);
}

TEST_CASE("with the wavelength as fifth variable the dispersion is inside the polynomials", "[compile]") {
  const Lens lens = lens_file("achromat.json");
  CompileOptions o;
  o.degree = 7;
  o.spectral = true;
  const CompiledLens c = compile_lens(lens, o);
  CHECK(c.num_vars == 5);
  for (double lambda : {450.0, 550.0, 650.0}) {
    const RayIn ray{4, 1, 0.01, -0.02, lambda};
    const TraceResult exact = trace_exact(lens, ray);
    const TraceResult p = evaluate_compiled(c, ray);
    REQUIRE(exact.valid());
    REQUIRE(p.valid());
    CAPTURE(lambda, exact.x, p.x);
    CHECK(std::hypot(p.x - exact.x, p.y - exact.y) < 2e-4);
  }
}

TEST_CASE("reverse tracing retraces a forward ray back to where it started", "[compile]") {
  const Lens lens = lens_file("tessar.json");
  CompileOptions o;
  o.degree = 9;
  o.reverse = true;
  const CompiledLens c = compile_lens(lens, o);
  const RayIn forward{2, 1, 0.02, -0.01, lens.wavelength_nm};
  const TraceResult image = trace_exact(lens, forward);
  REQUIRE(image.valid());
  // Seen from the image side (z mirrored), the returning ray has the opposite transverse direction.
  const TraceResult back = evaluate_compiled(c, RayIn{image.x, image.y, -image.dx, -image.dy, lens.wavelength_nm});
  REQUIRE(back.valid());
  CAPTURE(back.x, back.y, back.dx, back.dy);
  CHECK(std::abs(back.x - forward.x) < 1e-4);
  CHECK(std::abs(back.y - forward.y) < 1e-4);
  CHECK(std::abs(back.dx + forward.dx) < 1e-6);
  CHECK(std::abs(back.dy + forward.dy) < 1e-6);
}

TEST_CASE("the aperture systems block the rays the exact tracer blocks", "[compile]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.degree = 7;
  const CompiledLens c = compile_lens(lens, o);
  CHECK(c.apertures.size() == lens.surfaces.size());
  const BatchEvaluator batch(c);
  int agree = 0, total = 0;
  for (int i = -20; i <= 20; ++i)
    for (int j = -20; j <= 20; ++j) {
      const RayIn ray{i * 0.7, j * 0.7, 0.1, 0.0, lens.wavelength_nm};
      const TraceResult exact = trace_exact(lens, ray);
      const TraceResult p = evaluate_compiled(c, ray);
      TraceResult fast;
      batch.evaluate(&ray, 1, &fast);
      CHECK(fast.valid() == p.valid());
      agree += exact.valid() == p.valid();
      ++total;
    }
  CAPTURE(agree, total);
  CHECK(agree >= 0.98 * total);
}

namespace {

/// The double Gauss with central obscurations: a disc of 40 % of the stop's radius on the stop
/// and one of 3 mm on the front face (which an oblique beam meets off centre).
Lens obscured_double_gauss() {
  Lens lens = lens_file("double_gauss_50mm.json");
  for (Surface& s : lens.surfaces)
    if (s.stop) s.obscuration = 0.4 * s.semi_diameter;
  lens.surfaces[0].obscuration = 3;
  check_lens_geometry(lens, "obscured double Gauss");
  return lens;
}

/// Over the standard rays of `c`: how many the exact tracer's and the polynomials' verdicts share,
/// and how many pass the lens without its obscurations but not with them.
struct Vignetting {
  double agreement = 0;
  std::size_t obscured = 0, rays = 0;
};
Vignetting vignetting(const Lens& lens, const CompiledLens& c) {
  Lens clear = lens;
  for (Surface& s : clear.surfaces) s.obscuration = 0;
  const RaySet set = standard_rays(lens, ray_set_options_for(c, 3000));
  std::vector<TraceResult> fast(set.rays.size());
  BatchEvaluator(c).evaluate(set.rays.data(), set.rays.size(), fast.data());
  Vignetting v;
  std::size_t agree = 0;
  for (std::size_t i = 0; i < set.rays.size(); ++i) {
    const TraceResult exact = trace_exact(lens, set.rays[i]);
    const TraceResult reference = evaluate_compiled(c, set.rays[i]);
    CHECK(fast[i].valid() == reference.valid());  // the plan's test is the reference's
    agree += exact.valid() == reference.valid();
    v.obscured += !exact.valid() && trace_exact(clear, set.rays[i]).valid();
  }
  v.rays = set.rays.size();
  v.agreement = static_cast<double>(agree) / static_cast<double>(v.rays);
  return v;
}

}  // namespace

TEST_CASE("a central obscuration is an inner test on the rim's position system and blocks as the exact tracer does",
          "[compile]") {
  const Lens lens = obscured_double_gauss();
  CompileOptions o;
  o.degree = 7;
  const CompiledLens c = compile_lens(lens, o);
  REQUIRE(c.apertures.size() == lens.surfaces.size());  // no second system for the discs
  REQUIRE(c.symmetric);
  for (const Aperture& a : c.apertures) CHECK(a.obscuration == lens.surfaces[a.surface].obscuration);
  const Vignetting v = vignetting(lens, c);
  CAPTURE(v.agreement, v.obscured, v.rays);
  CHECK(v.obscured > v.rays / 10);  // the discs decide many of these rays
  CHECK(v.agreement >= 0.995);
  // The same in reverse: the obscurations stay with their surfaces.
  o.reverse = true;
  const CompiledLens r = compile_lens(lens, o);
  for (const Aperture& a : r.apertures)
    CHECK(a.obscuration == lens.surfaces[lens.surfaces.size() - 1 - static_cast<std::size_t>(a.surface)].obscuration);
}

TEST_CASE("a fit trains the obscuration's test on the rim's position system too", "[compile][fit]") {
  const Lens lens = obscured_double_gauss();
  CompileOptions o;
  o.degree = 7;
  o.fit = true;
  o.train_rays = 8000;
  const CompiledLens c = compile_lens(lens, o);
  REQUIRE(c.apertures.size() == lens.surfaces.size());
  const Vignetting v = vignetting(lens, c);
  CAPTURE(v.agreement, v.obscured, v.rays);
  CHECK(v.obscured > v.rays / 10);
  CHECK(v.agreement >= 0.995);
}

TEST_CASE("impossible compile options are errors with the flag and value", "[compile]") {
  const Lens lens = lens_file("singlet.json");
  CompileOptions o;
  o.degree = 16;
  CHECK_THROWS_WITH(compile_lens(lens, o), "--degree: must be between 1 and 15, got 16");
  o.degree = 0;
  CHECK_THROWS_AS(compile_lens(lens, o), Error);
}

TEST_CASE("compile cost: estimated from degree, variables and surfaces, refused beyond the memory", "[compile]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.degree = 15;
  o.spectral = true;
  const CompileCost c = estimate_compile_cost(lens, o);
  CHECK(c.num_vars == 5);
  CHECK(c.degree == 15);
  CHECK(c.surfaces == lens.surfaces.size());
  // The product table is C(2N + D, 2N) u32 entries: C(25, 10) = 3,268,760 (13 MB) here.
  CHECK(c.product_table_bytes >= 4.0 * 3268760);
  CHECK(c.bytes == Approx(c.product_table_bytes + c.polynomial_bytes + c.result_bytes));
  // Measured: this compile peaks at about 38 MB RSS (6 MB of it the binary and the glass
  // catalogue), and takes 0.5 to 1 s on the 2-core build machine.
  CAPTURE(c.bytes, c.seconds);
  CHECK(c.bytes > 20e6);
  CHECK(c.bytes < 100e6);
  CHECK(c.seconds > 0.1);
  CHECK(c.seconds < 5);

  // More degree, variables or surfaces never costs less.
  CompileOptions lower = o;
  lower.degree = 11;
  CHECK(estimate_compile_cost(lens, lower).bytes < c.bytes);
  lower.spectral = false;
  CHECK(estimate_compile_cost(lens, lower).bytes < estimate_compile_cost(lens, o).bytes);
  Lens fewer = lens;
  fewer.surfaces.resize(3);
  CHECK(estimate_compile_cost(fewer, o).seconds < c.seconds);

  // What fits passes; what does not is refused with both sizes.
  CHECK(machine_memory_bytes() > 64e6);
  CHECK_NOTHROW(check_compile_cost(c, machine_memory_bytes()));
  CompileCost huge = c;
  huge.bytes = 40.0 * 1024 * 1024 * 1024;
  CHECK_THROWS_WITH(check_compile_cost(huge, 16.0 * 1024 * 1024 * 1024),
                    "--degree 15 with 5 variables needs about 40 GiB, more than the 16 GiB this machine has");
}

namespace {
/// `lens` with each glass given a strong extinction table (alpha ~ 0.02 to 0.08 /mm), keeping its
/// dispersion: absorption the compiled transmittance must carry.
Lens absorbing(Lens lens) {
  for (Surface& s : lens.surfaces) {
    const OpticalMaterial& m = s.material;
    if (m.is_air()) continue;
    s.material = OpticalMaterial::catalogue_glass(m.maker(), m.name(), m.formula(), m.coefficients(), m.min_lambda_nm(),
                                                  m.max_lambda_nm(), {{0.45, 3e-6}, {0.55, 1.5e-6}, {0.65, 1e-6}});
  }
  return lens;
}
}  // namespace

TEST_CASE("the compiled transmittance carries the glasses' absorption, exp(-alpha l) as a series", "[compile]") {
  const Lens lens = absorbing(lens_file("cooke_triplet.json"));
  Lens clear = lens;
  clear.absorption = false;
  CompileOptions o;
  o.degree = 9;
  const CompiledLens c = compile_lens(lens, o);
  const CompiledLens c_clear = compile_lens(clear, o);
  for (const RayIn& ray : {RayIn{0, 0, 0, 0, lens.wavelength_nm}, RayIn{3, -2, 0.05, 0.03, lens.wavelength_nm},
                           RayIn{-4, 1, -0.08, 0.02, lens.wavelength_nm}}) {
    const TraceResult exact = trace_exact(lens, ray), exact_clear = trace_exact(clear, ray);
    const TraceResult p = evaluate_compiled(c, ray), p_clear = evaluate_compiled(c_clear, ray);
    REQUIRE(exact.valid());
    REQUIRE(p.valid());
    CAPTURE(ray.x, ray.y, ray.dx, ray.dy, exact.transmittance, exact_clear.transmittance, p.transmittance);
    // The absorption is large against the agreement asked for.
    CHECK(exact_clear.transmittance - exact.transmittance > 0.05);
    CHECK(std::abs(p.transmittance - exact.transmittance) < 1e-5);
    CHECK(std::abs(p_clear.transmittance - exact_clear.transmittance) < 1e-5);
  }
  SECTION("with the wavelength as variable, alpha(lambda) inside the polynomial") {
    o.spectral = true;
    o.wavelength_nm = 500;  // inside the table segment 450..550 nm, where k is linear
    const CompiledLens s = compile_lens(lens, o);
    for (double lambda : {460.0, 500.0, 540.0}) {
      const RayIn ray{2, 1, 0.02, -0.03, lambda};
      const TraceResult exact = trace_exact(lens, ray), p = evaluate_compiled(s, ray);
      REQUIRE(exact.valid());
      REQUIRE(p.valid());
      CAPTURE(lambda, exact.transmittance, p.transmittance);
      CHECK(std::abs(p.transmittance - exact.transmittance) < 1e-4);
    }
  }
}

TEST_CASE("the compiled transmittance carries the coatings' thin-film transmittance", "[compile]") {
  Lens lens = lens_file("cooke_triplet.json");
  // A two-layer antireflection stack on every glass surface, a single MgF2 layer on the last.
  for (Surface& s : lens.surfaces)
    if (!s.stop) s.coating = Coating{{ThinFilmLayer{1.38, 99.6}, ThinFilmLayer{2.05, 67}}};
  lens.surfaces.back().coating = Coating{{ThinFilmLayer{kMgF2Index, quarter_wave_thickness_nm(kMgF2Index, 550)}}};
  Lens bare = lens_file("cooke_triplet.json");
  CompileOptions o;
  o.degree = 9;
  const CompiledLens c = compile_lens(lens, o);
  for (const RayIn& ray : {RayIn{0, 0, 0, 0, lens.wavelength_nm}, RayIn{3, -2, 0.05, 0.03, lens.wavelength_nm},
                           RayIn{-4, 1, -0.08, 0.02, lens.wavelength_nm}}) {
    const TraceResult exact = trace_exact(lens, ray), p = evaluate_compiled(c, ray);
    REQUIRE(exact.valid());
    REQUIRE(p.valid());
    CAPTURE(ray.x, ray.y, ray.dx, ray.dy, exact.transmittance, p.transmittance);
    CHECK(std::abs(exact.transmittance - trace_exact(bare, ray).transmittance) > 0.01);
    CHECK(std::abs(p.transmittance - exact.transmittance) < 1e-5);
  }
  SECTION("reversed: the light meets the layers in the opposite order") {
    o.reverse = true;
    const CompiledLens r = compile_lens(lens, o);
    const ExactReference ref = exact_reference(lens, r);
    const RayIn ray{1, -0.5, 0.02, 0.01, lens.wavelength_nm};
    const TraceResult exact = trace_exact(ref.lens, ray, ref.options), p = evaluate_compiled(r, ray);
    REQUIRE(exact.valid());
    REQUIRE(p.valid());
    CHECK(std::abs(p.transmittance - exact.transmittance) < 1e-5);
  }
}

TEST_CASE("compile_ghosts: every ghost of a lens, filtered by intensity and count", "[compile][ghost]") {
  const Lens lens = lens_file("cooke_triplet.json");
  CompileOptions o;
  o.degree = 3;
  const auto all = compile_ghosts(lens, o);
  REQUIRE(all.size() == ghost_paths(lens).size());
  double brightest = 0;
  for (const CompiledGhost& g : all) {
    CAPTURE(g.path.first, g.path.second, g.intensity);
    // Two uncoated reflections of a few percent each, times the transmittances.
    CHECK(g.intensity > 1e-5);
    CHECK(g.intensity < 0.01);
    // The intensity is the ghost's exact transmittance on the axis ray.
    CHECK(g.intensity ==
          Approx(trace_exact(ghost_lens(lens, g.path), RayIn{0, 0, 0, 0, lens.wavelength_nm}).transmittance)
              .epsilon(1e-9));
    brightest = std::max(brightest, g.intensity);
  }
  const auto three = compile_ghosts(lens, o, 0, 3);
  REQUIRE(three.size() == 3);
  for (const CompiledGhost& g : three)
    for (const CompiledGhost& other : all) {
      const bool kept = std::any_of(three.begin(), three.end(), [&](const CompiledGhost& k) {
        return k.path.first == other.path.first && k.path.second == other.path.second;
      });
      if (!kept) CHECK(other.intensity <= g.intensity);
    }
  CHECK(compile_ghosts(lens, o, brightest).size() == 1);
  o.reverse = true;
  CHECK_THROWS_WITH(compile_ghosts(lens, o), Catch::Contains("not with --reverse"));
}

// Why ghost [6, 5] of the Cooke triplet (reflected inside its last element) is the one ghost that
// no degree or fit gets right on the sensor: the twice-reflected light leaves the last surface
// at up to ~80 degrees, and the 77 mm to the sensor multiply a direction error by
// d tan / d sin = 1 / cos^3 (some 300 near sin 0.99). On the plane of the last vertex the same
// expansion is close; on the sensor it is tens of millimetres off. (README, Ghosts.)
TEST_CASE("compile_ghosts: ghost [6, 5] of the Cooke triplet is accurate where it leaves the lens, not on the sensor",
          "[compile][ghost]") {
  const Lens lens = lens_file("cooke_triplet.json");
  CompileOptions o;
  o.degree = 7;
  struct Result {
    double rms_um = 0, max_exit_sin = 0;
    std::size_t rays = 0;
  };
  auto measure = [&](const Lens& ghost) {
    const CompiledLens c = compile_lens(ghost, o);
    const ExactReference ref = exact_reference(ghost, c);
    const RaySet set = standard_rays(ghost, ray_set_options_for(c, 4000));
    Result r;
    double sum = 0;
    for (const RayIn& ray : set.rays) {
      const TraceResult p = evaluate_compiled(c, ray), e = trace_exact(ref.lens, ray, ref.options);
      if (!p.valid() || !e.valid()) continue;
      sum += (p.x - e.x) * (p.x - e.x) + (p.y - e.y) * (p.y - e.y);
      ++r.rays;
      r.max_exit_sin = std::max(r.max_exit_sin, std::hypot(e.dx, e.dy));
    }
    r.rms_um = 1000 * std::sqrt(sum / static_cast<double>(std::max<std::size_t>(1, r.rays)));
    return r;
  };
  const Lens to_sensor = ghost_lens(lens, GhostPath{6, 5});
  Lens to_exit = to_sensor;
  to_exit.surfaces.back().thickness = 0;  // the output plane at the last vertex
  const Result sensor = measure(to_sensor), exit = measure(to_exit);
  WARN("ghost [6, 5], degree 7: on the sensor " << sensor.rays << " rays, RMS " << sensor.rms_um
                                                << " um; on the last vertex plane " << exit.rays << " rays, RMS "
                                                << exit.rms_um << " um; largest exit sin " << sensor.max_exit_sin);
  REQUIRE(sensor.rays > 100);
  REQUIRE(exit.rays > 100);
  CHECK(sensor.max_exit_sin > 0.95);
  CHECK(sensor.rms_um > 10000);
  CHECK(exit.rms_um < 300);
}
