// The exact tracer against closed-form optics: a plate, a mirror, total internal reflection,
// rims, invalid rays.
#include <catch2/catch.hpp>

#include <cmath>

#include "optics/tracer.h"
#include "surface_builder.h"

using namespace polyopt;
using polyopt::test::surface;

TEST_CASE("a plane-parallel plate shifts a tilted ray by the textbook amount", "[tracer]") {
  const double n = 1.5, t = 10;
  Lens lens;
  lens.surfaces = {surface(0, t, 50, OpticalMaterial::constant(n)), surface(0, 20, 50)};
  const double angle = 0.3;
  RayIn ray{0, 0, std::sin(angle), 0, 550};
  const TraceResult r = trace_exact(lens, ray);
  REQUIRE(r.valid());
  const double inside = std::asin(std::sin(angle) / n);
  const double expected = t * std::tan(inside) + 20 * std::tan(angle);
  CHECK(r.x == Approx(expected).epsilon(1e-12));
  CHECK(r.dx == Approx(std::sin(angle)).epsilon(1e-12));
  // Normal incidence: (1 - R)^2 with R = ((n - 1) / (n + 1))^2.
  const TraceResult axial = trace_exact(lens, RayIn{1, 2, 0, 0, 550});
  const double R = std::pow((n - 1) / (n + 1), 2);
  CHECK(axial.transmittance == Approx((1 - R) * (1 - R)).epsilon(1e-12));
}

TEST_CASE("a concave mirror focuses parallel rays at R/2, travelling back toward -z", "[tracer]") {
  Lens lens;
  Surface mirror = surface(-200, -100, 40);
  mirror.reflect = true;
  lens.surfaces = {mirror};
  for (double h : {0.5, 1.0, 2.0}) {
    const TraceResult r = trace_exact(lens, RayIn{h, 0, 0, 0, 550});
    REQUIRE(r.valid());
    CAPTURE(h, r.x);
    CHECK(std::abs(r.x) < 1e-4 * h * h * h);  // spherical aberration only, of third order
    CHECK(r.dx < 0);
    CHECK(r.transmittance == 1.0);
  }
}

TEST_CASE("total internal reflection, rims, the stop and invalid rays block with their reason", "[tracer]") {
  Lens lens;
  // A glass block: the ray enters through a flat face and meets a steep flat exit... use a
  // strongly curved exit surface so that off-axis rays exceed the critical angle.
  lens.surfaces = {surface(0, 5, 20, OpticalMaterial::constant(1.8)), surface(-6, 10, 5.9)};
  const TraceResult tir = trace_exact(lens, RayIn{5.5, 0, 0, 0, 550});
  CHECK(tir.reason == BlockReason::total_internal_reflection);
  CHECK(tir.surface == 1);
  CHECK(std::isnan(tir.x));

  Lens rims;
  Surface stop = surface(0, 10, 3);
  stop.stop = true;
  rims.surfaces = {surface(50, 2, 10, OpticalMaterial::constant(1.5)), surface(0, 5, 10), stop};
  const TraceResult outside = trace_exact(rims, RayIn{10.5, 0, 0, 0, 550});
  CHECK(outside.reason == BlockReason::rim);
  CHECK(outside.surface == 0);
  const TraceResult at_stop = trace_exact(rims, RayIn{4, 0, 0, 0, 550});
  CHECK(at_stop.reason == BlockReason::stop);
  CHECK(at_stop.surface == 2);
  CHECK(trace_exact(rims, RayIn{0, 0, 0.8, 0.6, 550}).reason == BlockReason::invalid_ray);
  CHECK(trace_exact(rims, RayIn{NAN, 0, 0, 0, 550}).reason == BlockReason::invalid_ray);
  TraceOptions no_rims;
  no_rims.check_rims = false;
  CHECK(trace_exact(rims, RayIn{4, 0, 0, 0, 550}, no_rims).valid());
}

TEST_CASE("no blocked ray carries numbers and no passing ray carries NaN", "[tracer]") {
  Lens lens;
  lens.surfaces = {surface(20, 4, 9, OpticalMaterial::constant(1.7)), surface(-20, 30, 9)};
  for (int i = -12; i <= 12; ++i)
    for (int j = -12; j <= 12; ++j) {
      const double dx = i / 13.0, dy = j / 13.0;
      const TraceResult r = trace_exact(lens, RayIn{i * 0.9, -j * 0.8, dx * 0.9, dy * 0.9, 550});
      if (r.valid()) {
        CHECK(std::isfinite(r.x));
        CHECK(std::isfinite(r.transmittance));
      } else {
        CHECK(std::isnan(r.x));
        CHECK(std::isnan(r.transmittance));
      }
    }
}

TEST_CASE("edge cases: a ray exactly on a rim passes, grazing and far-travelling rays stay finite", "[tracer]") {
  Lens lens;
  lens.surfaces = {surface(0, 5, 10, OpticalMaterial::constant(1.5)), surface(0, 1e6, 10)};
  // Exactly on the rim of both flat surfaces: a point on the rim passes (docs/conventions.md).
  const TraceResult on_rim = trace_exact(lens, RayIn{10, 0, 0, 0, 550});
  CHECK(on_rim.valid());
  const TraceResult beyond = trace_exact(lens, RayIn{std::nextafter(10.0, 11.0), 0, 0, 0, 550});
  CHECK(beyond.reason == BlockReason::rim);
  // A million millimetres of travel.
  const TraceResult far = trace_exact(lens, RayIn{0, 0, 1e-6, 0, 550});
  REQUIRE(far.valid());
  CHECK(std::isfinite(far.x));
  // Grazing incidence onto the glass: passes with almost no transmittance, or is blocked, but
  // never carries a NaN.
  for (double s : {0.99, 0.999999, 1.0 - 1e-15}) {
    const TraceResult g = trace_exact(lens, RayIn{0, 0, s, 0, 550});
    CAPTURE(s, g.x, g.transmittance, to_string(g.reason));
    if (g.valid()) {
      CHECK(std::isfinite(g.x));
      CHECK(g.transmittance >= 0.0);
      CHECK(g.transmittance <= 1.0);
    } else {
      CHECK(std::isnan(g.x));
    }
  }
}

TEST_CASE("a central obscuration blocks the rays that meet its disc, as a rim blocks, and passes the others",
          "[tracer]") {
  // A plate of n = 1.5, 10 mm thick, both faces 10 mm in radius; a disc of 2 mm on the front face
  // and of 3 mm on the back. A ray parallel to the axis meets both faces at its own height; a
  // tilted one reaches the back face shifted by t tan(asin(sin(theta) / n)).
  const double n = 1.5, t = 10;
  Lens lens;
  lens.surfaces = {surface(0, t, 10, OpticalMaterial::constant(n)), surface(0, 20, 10)};
  lens.surfaces[0].obscuration = 2;
  lens.surfaces[1].obscuration = 3;
  for (double theta : {0.0, 0.1, -0.2})
    for (int k = -40; k <= 40; ++k) {
      const double x = k * 0.25;
      const TraceResult r = trace_exact(lens, RayIn{x, 0.5, std::sin(theta), 0, 550});
      const double back = x + t * std::tan(std::asin(std::sin(theta) / n));
      CAPTURE(theta, x, back, to_string(r.reason), r.surface);
      if (x * x + 0.25 < 4) {
        CHECK(r.reason == BlockReason::rim);
        CHECK(r.surface == 0);
      } else if (back * back + 0.25 < 9) {
        CHECK(r.reason == BlockReason::rim);
        CHECK(r.surface == 1);
      } else if (x * x + 0.25 <= 100 && back * back + 0.25 <= 100) {
        CHECK(r.valid());
      }
    }
  // The disc's edge passes, as the rim's does.
  CHECK(trace_exact(lens, RayIn{3, 0, 0, 0, 550}).valid());
  CHECK(trace_exact(lens, RayIn{std::nextafter(3.0, 0.0), 0, 0, 0, 550}).reason == BlockReason::rim);
  // Without rims, no obscuration either (the training rays of a fit are traced so).
  TraceOptions no_rims;
  no_rims.check_rims = false;
  CHECK(trace_exact(lens, RayIn{0, 0, 0, 0, 550}, no_rims).valid());

  // On a curved face a ray parallel to the axis meets it at its own (x, y) as well; on the stop
  // the block is reported as the stop's.
  Lens curved;
  Surface stop = surface(0, 5, 6);
  stop.stop = true;
  stop.obscuration = 1.5;
  curved.surfaces = {stop, surface(40, 4, 10, OpticalMaterial::constant(n)), surface(-40, 30, 10)};
  curved.surfaces[1].obscuration = 2.5;
  const TraceResult at_stop = trace_exact(curved, RayIn{0, 1.4, 0, 0, 550});
  CHECK(at_stop.reason == BlockReason::stop);
  CHECK(at_stop.surface == 0);
  const TraceResult at_face = trace_exact(curved, RayIn{0, 2.4, 0, 0, 550});
  CHECK(at_face.reason == BlockReason::rim);
  CHECK(at_face.surface == 1);
  CHECK(trace_exact(curved, RayIn{0, 2.6, 0, 0, 550}).valid());
}

namespace {
/// A constant-index glass with an extinction table strong enough to see (alpha ~ 0.03 /mm).
OpticalMaterial absorber(double n) {
  return OpticalMaterial::catalogue_glass("TEST", "ABSORBER", DispersionFormula::constant, {n}, 300, 2000,
                                          {{0.45, 3e-6}, {0.55, 1.5e-6}, {0.65, 1e-6}});
}
}  // namespace

TEST_CASE("a thick absorbing slab attenuates by Beer-Lambert over the slanted path", "[tracer]") {
  const double n = 1.5, t = 60;
  Lens lens;
  lens.surfaces = {surface(0, t, 80, absorber(n)), surface(0, 20, 80)};
  Lens clear = lens;
  clear.absorption = false;
  for (const double angle : {0.0, 0.2, 0.5}) {
    for (const double lambda : {420.0, 500.0, 600.0}) {
      const RayIn ray{1, -2, std::sin(angle), 0, lambda};
      const TraceResult absorbed = trace_exact(lens, ray), fresnel = trace_exact(clear, ray);
      REQUIRE(absorbed.valid());
      // The path in the slab is t / cos(theta') with sin(theta') = sin(theta) / n; alpha =
      // 4 pi k / lambda with k read off the table by hand.
      const double inside = std::asin(std::sin(angle) / n);
      const double k = lambda < 450   ? 3e-6
                       : lambda < 550 ? 3e-6 - 1.5e-6 * (lambda - 450) / 100
                                      : 1.5e-6 - 0.5e-6 * (lambda - 550) / 100;
      const double alpha = 4 * std::acos(-1.0) * k / (lambda * 1e-6);
      CAPTURE(angle, lambda, alpha);
      CHECK(absorbed.transmittance / fresnel.transmittance ==
            Approx(std::exp(-alpha * t / std::cos(inside))).epsilon(1e-12));
      CHECK(absorbed.x == fresnel.x);
    }
  }
}

TEST_CASE("absorption follows the path between curved surfaces, hit point to hit point", "[tracer]") {
  // Plano-convex, flat side first: a ray parallel to the axis at height h enters normally and
  // meets the convex rear (R < 0) at z = t + sag(h), sag = c h^2 / (1 + sqrt(1 - c^2 h^2)).
  const double n = 1.6, t = 12, R = -30;
  Lens lens;
  lens.surfaces = {surface(0, t, 20, absorber(n)), surface(R, 50, 20)};
  Lens clear = lens;
  clear.absorption = false;
  const double alpha = absorber(n).absorption_coefficient(550.0);
  for (const double h : {0.0, 5.0, 10.0, 15.0}) {
    const TraceResult a = trace_exact(lens, RayIn{0, h, 0, 0, 550}), f = trace_exact(clear, RayIn{0, h, 0, 0, 550});
    REQUIRE(a.valid());
    const double c = 1 / R, sag = c * h * h / (1 + std::sqrt(1 - c * c * h * h));
    CAPTURE(h, sag);
    CHECK(a.transmittance / f.transmittance == Approx(std::exp(-alpha * (t + sag))).epsilon(1e-12));
  }
  // The glass after the last surface absorbs up to the image plane too.
  Lens immersed;
  immersed.surfaces = {surface(0, 10, 20), surface(0, 25, 20, absorber(n))};
  const TraceResult a = trace_exact(immersed, RayIn{0, 0, 0, 0, 550});
  const double r = std::pow((n - 1) / (n + 1), 2);
  CHECK(a.transmittance == Approx((1 - r) * std::exp(-alpha * 25)).epsilon(1e-12));
}

TEST_CASE("a coated slab transmits the product of its two coated interfaces", "[tracer]") {
  // Quarter-wave MgF2 on both faces of a 1.52 slab, at normal incidence: each face transmits
  // 1 - ((ns - n1^2) / (ns + n1^2))^2 (the exit face is the same stack seen from the glass).
  const double ns = 1.52, n1 = kMgF2Index;
  Lens lens;
  lens.surfaces = {surface(0, 10, 20, OpticalMaterial::constant(ns)), surface(0, 30, 20)};
  const Coating coating{{ThinFilmLayer{n1, quarter_wave_thickness_nm(n1, 550)}}};
  lens.surfaces[0].coating = coating;
  lens.surfaces[1].coating = coating;
  const TraceResult r = trace_exact(lens, RayIn{1, 1, 0, 0, 550});
  const double face = 1 - std::pow((ns - n1 * n1) / (ns + n1 * n1), 2);
  CHECK(r.transmittance == Approx(face * face).epsilon(1e-13));
  // Obliquely, each face as coated_interface gives it; the ray's path is the uncoated one.
  const double sin_i = 0.4, cos_i = std::sqrt(1 - sin_i * sin_i), sin_g = sin_i / ns,
               cos_g = std::sqrt(1 - sin_g * sin_g);
  const TraceResult o = trace_exact(lens, RayIn{1, 1, sin_i, 0, 600});
  Lens bare = lens;
  bare.surfaces[0].coating = bare.surfaces[1].coating = Coating{};
  const double front = coated_interface(coating, 1.0, ns, cos_i, cos_g, 600.0).transmittance;
  const double back = coated_interface(coating, ns, 1.0, cos_g, cos_i, 600.0).transmittance;
  CHECK(o.transmittance == Approx(front * back).epsilon(1e-13));
  CHECK(o.x == trace_exact(bare, RayIn{1, 1, sin_i, 0, 600}).x);
}
