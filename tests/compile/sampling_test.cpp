// Aperture sampling against the exact aiming and against brute force: the rays
// found, traced exactly, reach the sensor point and the stop point; the weights
// integrate to the brute-force irradiance; stopping down; light tracing; bad
// inputs.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "base/error.h"
#include "compile/compiler.h"
#include "compile/prescription.h"
#include "compile/ray_aiming.h"
#include "compile/sampling.h"

using namespace polyopt;

namespace {

Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }

/// Stop points on a square grid clipped to the unit disc (uniform), plus a ring
/// at 0.98.
std::vector<std::array<double, 2>> stop_points(int n) {
  std::vector<std::array<double, 2>> p;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double u = -1 + (i + 0.5) * 2.0 / n, v = -1 + (j + 0.5) * 2.0 / n;
      if (u * u + v * v <= 1) p.push_back({u, v});
    }
  return p;
}

/// Sensor points: centre, along x, y and the diagonal to `fraction` of the
/// half-diagonal.
std::vector<std::array<double, 2>> sensor_points(const Lens& lens, double fraction) {
  const double w = 0.5 * lens.sensor_width_mm * fraction, h = 0.5 * lens.sensor_height_mm * fraction;
  return {{0, 0}, {w, 0}, {0, -h}, {0.5 * w, 0.5 * h}, {w, h}, {-w, -h}};
}

struct Agreement {
  int exact_valid = 0,
      converged = 0;  ///< converged: Newton did, whatever the rims say
  int valid = 0;      ///< converged and passes the polynomials' rim tests
  double max_landing_um = 0,
         max_stop_error = 0;   ///< stop error as a fraction of the full stop radius
  double max_residual_um = 0;  ///< the polynomials' own landing of the ray found (Newton's residual)
  double mean_iterations = 0;
  std::string failures;  ///< the first few points the polynomials do not solve
};

/// Every (sensor, stop) point that the exact aiming solves: does the polynomial
/// solve it, and where does the ray found go through the exact lens?
Agreement agreement(const Lens& lens, const CompiledLens& compiled, double fraction, int grid, double scale = 1) {
  const ApertureSampler poly(compiled);
  const ExactApertureSampler exact(lens, compiled);
  const ExactReference ref = exact_reference(lens, compiled);
  Lens scaled = ref.lens;
  for (Surface& s : scaled.surfaces)
    if (s.stop) s.semi_diameter *= scale;
  std::vector<std::array<double, 2>> hits;
  TraceOptions opts = ref.options;
  opts.hits = &hits;
  std::size_t stop_index = 0;
  for (std::size_t i = 0; i < scaled.surfaces.size(); ++i)
    if (scaled.surfaces[i].stop) stop_index = i;
  const double r = poly.stop_radius() * scale;
  Agreement a;
  auto uvs = stop_points(grid);
  for (double ring : {0.98, 0.999})
    for (int k = 0; k < 16; ++k) uvs.push_back({ring * std::cos(k * M_PI / 8), ring * std::sin(k * M_PI / 8)});
  for (const auto& s : sensor_points(lens, fraction))
    for (const auto& uv : uvs) {
      const ApertureSample e = exact.sample(s.data(), uv.data(), compiled.wavelength_nm, scale);
      if (!e.valid) continue;
      ++a.exact_valid;
      const ApertureSample p = poly.sample(s.data(), uv.data(), compiled.wavelength_nm, scale);
      a.converged += p.status != SampleStatus::no_convergence;
      if (!p.valid) {
        if (a.exact_valid - a.valid < 6)
          a.failures += "sensor (" + std::to_string(s[0]) + ", " + std::to_string(s[1]) + ") stop (" +
                        std::to_string(uv[0]) + ", " + std::to_string(uv[1]) + "): " + describe(p.status, p.surface) +
                        "; ";
        continue;
      }
      ++a.valid;
      a.mean_iterations += p.iterations;
      RayIn ray{p.ray[0], p.ray[1], p.ray[2], p.ray[3], compiled.wavelength_nm};
      TraceOptions o = opts;
      o.check_rims = false;
      const TraceResult t = trace_exact(scaled, ray, o);
      if (compiled.reverse) {
        // The ray is the sensor ray; the stop crossing is what matters (its
        // start is the point).
      } else {
        a.max_landing_um = std::max(a.max_landing_um, 1e3 * std::hypot(t.x - s[0], t.y - s[1]));
      }
      const auto& h = hits[stop_index];
      a.max_stop_error =
          std::max(a.max_stop_error, std::hypot(h[0] - uv[0] * r, h[1] - uv[1] * r) / poly.stop_radius());
      if (!compiled.reverse) {
        const TraceResult q = evaluate_compiled(compiled, ray);
        a.max_residual_um = std::max(a.max_residual_um, 1e3 * std::hypot(q.x - s[0], q.y - s[1]));
      }
    }
  a.mean_iterations /= std::max(1, a.valid);
  return a;
}

}  // namespace

TEST_CASE("the derivative of a sparse polynomial matches central differences", "[sampling]") {
  const CompiledLens c = compile_lens(lens_file("cooke_triplet.json"));
  const double x[5] = {2.0, -1.5, 0.08, 0.05, 0};
  for (int v = 0; v < 4; ++v) {
    const SparsePoly d = derivative(c.main[0], v);
    double xp[5], xm[5];
    std::copy(x, x + 5, xp), std::copy(x, x + 5, xm);
    const double h = 1e-5;
    xp[v] += h, xm[v] -= h;
    const double fd = (c.main[0].evaluate(xp) - c.main[0].evaluate(xm)) / (2 * h);
    CAPTURE(v, d.evaluate(x), fd);
    CHECK(std::abs(d.evaluate(x) - fd) < 1e-6 * (1 + std::abs(fd)));
    CHECK(d.max_degree() <= c.main[0].max_degree() - 1);
  }
}

TEST_CASE("sample_aperture agrees with the exact aiming over field and stop", "[sampling]") {
  struct Case {
    const char* lens;
    int degree;
    bool reverse;
    bool fit;
    double max_landing_um;  // the polynomial's own error at 90 % of the field,
                            // at the stop's rim (measured)
    bool stretched = false;  // the fit's pupil variable stretched toward its rim
  };
  // The fit of the double Gauss has its pupil variable stretched toward its rim (by default;
  // docs/fitting.md, The rim stretch): the sampler's Newton runs in the stretched variables.
  for (const Case& k :
       {Case{"double_gauss_50mm.json", 7, false, false, 20}, Case{"cooke_triplet.json", 7, false, false, 30},
        Case{"tessar.json", 7, false, false, 10}, Case{"wide_angle_28mm.json", 9, false, true, 30},
        Case{"double_gauss_50mm.json", 7, false, true, 3, true}, Case{"double_gauss_50mm.json", 7, true, false, 0}}) {
    const Lens lens = lens_file(k.lens);
    CompileOptions o;
    o.degree = k.degree;
    o.reverse = k.reverse;
    o.fit = k.fit;
    const CompiledLens c = compile_lens(lens, o);
    REQUIRE(c.input.stretched() == k.stretched);
    for (double scale : {1.0, 0.5}) {
      const Agreement a = agreement(lens, c, 0.9, 16, scale);
      INFO(k.lens << (k.reverse ? " reverse" : "") << " stop scale " << scale << ": " << a.converged << " of "
                  << a.exact_valid << " converged, " << a.valid << " pass the rims, landing within " << a.max_landing_um
                  << " um, stop within " << 100 * a.max_stop_error << " % of its radius, residual " << a.max_residual_um
                  << " um, " << a.mean_iterations << " Newton steps; " << a.failures);
      REQUIRE(a.exact_valid > 250);
      CHECK(a.converged >= 0.999 * a.exact_valid);
      // The polynomials' rim tests agree with the exact tracer's (a fit's
      // differ at the rim of the stop).
      CHECK(a.valid >= 0.98 * a.exact_valid);
      CHECK(a.max_landing_um <= k.max_landing_um);
      CHECK(a.max_residual_um < 1e-3);  // so the landing error is the polynomials' own
      CHECK(a.max_stop_error < 1e-3);
      CHECK(a.mean_iterations < 4);
    }
  }
}

TEST_CASE("the landing error is the polynomial's own: it falls with the degree", "[sampling]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  double previous = INFINITY;
  for (int degree : {5, 7, 9}) {
    CompileOptions o;
    o.degree = degree;
    const Agreement a = agreement(lens, compile_lens(lens, o), 0.7, 8);
    CAPTURE(degree, a.max_landing_um);
    CHECK(a.max_landing_um < previous);
    previous = a.max_landing_um;
  }
  CHECK(previous < 5.0);  // at 70 % of the field, over the whole stop, with degree 9
}

TEST_CASE(
    "the weights integrate to the brute-force irradiance (relative "
    "illumination)",
    "[sampling]") {
  struct Case {
    const char* lens;
    bool reverse;
    double scale;
  };
  for (const Case& k : {Case{"double_gauss_50mm.json", false, 1.0}, Case{"double_gauss_50mm.json", false, 0.5},
                        Case{"double_gauss_50mm.json", true, 1.0}}) {
    const Lens lens = lens_file(k.lens);
    CompileOptions o;
    o.degree = 7;
    o.reverse = k.reverse;
    const CompiledLens c = compile_lens(lens, o);
    const ApertureSampler poly(c);
    const ExactApertureSampler exact(lens, c);
    const auto uvs = stop_points(64);
    double centre_brute = 0, centre_poly = 0;
    for (const auto& s : sensor_points(lens, 0.9)) {
      double sum_poly = 0, sum_exact = 0;
      for (const auto& uv : uvs) {
        sum_poly += poly.sample(s.data(), uv.data(), c.wavelength_nm, k.scale).weight;
        sum_exact += exact.sample(s.data(), uv.data(), c.wavelength_nm, k.scale).weight;
      }
      const double e_poly = sum_poly / uvs.size(), e_exact = sum_exact / uvs.size();
      const double brute = exact.brute_force_irradiance(s.data(), c.wavelength_nm, k.scale, 400);
      if (s[0] == 0 && s[1] == 0) centre_brute = brute, centre_poly = e_poly;
      INFO(k.lens << (k.reverse ? " reverse" : "") << " scale " << k.scale << ", sensor (" << s[0] << ", " << s[1]
                  << "): irradiance poly " << e_poly << ", exact " << e_exact << ", brute force " << brute
                  << "; relative illumination brute " << brute / centre_brute << ", poly " << e_poly / centre_poly);
      REQUIRE(brute > 0);
      CHECK(std::abs(e_poly / brute - 1) < 0.01);
      CHECK(std::abs(e_exact / brute - 1) < 0.01);
      CHECK(std::abs((e_poly / centre_poly) / (brute / centre_brute) - 1) < 0.01);
    }
  }
}

TEST_CASE("stopping down scales the on-axis irradiance with the stop area", "[sampling]") {
  const CompiledLens c = compile_lens(lens_file("double_gauss_50mm.json"));
  const ApertureSampler poly(c);
  const double centre[2] = {0, 0};
  double e[2] = {0, 0};
  const auto uvs = stop_points(40);
  for (int k = 0; k < 2; ++k)
    for (const auto& uv : uvs) e[k] += poly.sample(centre, uv.data(), c.wavelength_nm, k == 0 ? 1.0 : 0.5).weight;
  // Paraxially E ~ 1/N^2: half the radius, a quarter of the light (the pupil's
  // aberration moves it little).
  CAPTURE(e[1] / e[0]);
  CHECK(std::abs(e[1] / e[0] - 0.25) < 0.01);
  const double scale = stop_scale_for_fstop(c, 2 * c.paraxial.y.f_number, "--fstop");
  CHECK(std::abs(scale - 0.5) < 1e-12);
  CHECK_THROWS_WITH(stop_scale_for_fstop(c, 0.5 * c.paraxial.y.f_number, "--fstop"),
                    Catch::Contains("--fstop") && Catch::Contains("faster than the lens's own"));
  CHECK_THROWS_AS(stop_scale_for_fstop(c, NAN, "--fstop"), Error);
}

TEST_CASE(
    "light tracing from a direction and from a point returns the ray "
    "sample_aperture finds",
    "[sampling]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.degree = 7;
  const CompiledLens c = compile_lens(lens, o);
  const ApertureSampler poly(c);
  int checked = 0;
  for (double distance : {0.0, 2000.0}) {
    const double object[2] = {distance == 0 ? 0.15 : 300.0, distance == 0 ? -0.1 : -200.0};
    for (const auto& uv : stop_points(6)) {
      const LightSample l = poly.trace_light(object, distance, uv.data(), c.wavelength_nm);
      if (!l.valid) continue;
      // Back from where it lands through the same stop point: the same ray.
      const ApertureSample s = poly.sample(l.sensor.data(), uv.data(), c.wavelength_nm);
      REQUIRE(s.valid);
      for (int k = 0; k < 4; ++k) CHECK(std::abs(s.ray[k] - l.ray[k]) < 1e-7);
      CHECK(l.weight > 0);
      ++checked;
    }
  }
  CHECK(checked > 30);
  CompileOptions r;
  r.reverse = true;
  const CompiledLens reverse = compile_lens(lens, r);
  const double object[2] = {0, 0}, uv[2] = {0, 0};
  CHECK_THROWS_WITH(ApertureSampler(reverse).trace_light(object, 0, uv, 550), Catch::Contains("forward lens"));
}

TEST_CASE(
    "light tracing through the polynomials agrees with the exact light tracing, and both carry the "
    "brute-force flux",
    "[sampling]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.degree = 7;
  const CompiledLens c = compile_lens(lens, o);
  const ApertureSampler poly(c);
  const ExactApertureSampler exact(lens, c);
  struct Case {
    double distance;  // 0: a direction at infinity
    double object[2];
    double scale;
  };
  TraceOptions to;
  to.image_distance_mm = c.image_distance_mm;
  // Half the side of the brute force's grid on the first vertex plane: an oblique ray meets the
  // curved first surface inside its rim from beyond it on the vertex plane.
  const double box = 1.5 * lens.surfaces[0].semi_diameter;
  for (const Case& k :
       {Case{0, {0, 0}, 1}, Case{0, {0.2, -0.12}, 1}, Case{0, {0.2, -0.12}, 0.5}, Case{3000, {-600, 400}, 1}}) {
    const auto uvs = stop_points(64);
    double sum_poly = 0, sum_exact = 0, worst_landing = 0, worst_ray = 0;
    int both = 0, only_one = 0;
    for (const auto& uv : uvs) {
      const LightSample p = poly.trace_light(k.object, k.distance, uv.data(), c.wavelength_nm, k.scale);
      const LightSample e = exact.trace_light(k.object, k.distance, uv.data(), c.wavelength_nm, k.scale);
      sum_poly += p.weight;
      sum_exact += e.weight;
      if (p.valid != e.valid) ++only_one;
      if (!p.valid || !e.valid) continue;
      ++both;
      worst_landing = std::max(worst_landing, std::hypot(p.sensor[0] - e.sensor[0], p.sensor[1] - e.sensor[1]));
      for (int i = 0; i < 4; ++i) worst_ray = std::max(worst_ray, std::abs(p.ray[i] - e.ray[i]));
      // The exact ray, traced by the exact tracer, lands where the exact light tracing says.
      const TraceResult t = trace_exact(lens, RayIn{e.ray[0], e.ray[1], e.ray[2], e.ray[3], c.wavelength_nm}, to);
      REQUIRE(t.valid());
      CHECK(std::hypot(t.x - e.sensor[0], t.y - e.sensor[1]) < 1e-9);
    }
    // Brute force: rays through a fine grid over the first vertex plane, each traced exactly (every
    // rim, the stop scaled), the sum of T times the solid angle (point) or the projected area
    // (direction) of its cell: the flux that the mean weight over uniform stop points estimates.
    Lens stopped = lens;
    for (Surface& s : stopped.surfaces)
      if (s.stop) s.semi_diameter *= k.scale;
    const int n = 600;
    const double cell = 2 * box / n;
    double brute = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const double x = -box + (i + 0.5) * cell, y = -box + (j + 0.5) * cell;
        RayIn ray{x, y, k.object[0], k.object[1], c.wavelength_nm};
        double density = std::sqrt(1 - ray.dx * ray.dx - ray.dy * ray.dy);
        if (k.distance > 0) {
          const double rx = x - k.object[0], ry = y - k.object[1], r = std::hypot(rx, ry, k.distance);
          ray.dx = rx / r, ray.dy = ry / r;
          density = k.distance / (r * r * r);
        }
        const TraceResult t = trace_exact(stopped, ray, to);
        if (t.valid()) brute += t.transmittance * density * cell * cell;
      }
    const double e_poly = sum_poly / uvs.size(), e_exact = sum_exact / uvs.size();
    INFO("object (" << k.object[0] << ", " << k.object[1] << ") at " << k.distance << " mm, stop scale " << k.scale
                    << ": flux poly " << e_poly << ", exact " << e_exact << ", brute force " << brute << "; " << both
                    << " valid in both, " << only_one << " in one; worst landing difference " << worst_landing
                    << " mm, ray " << worst_ray);
    REQUIRE(brute > 0);
    CHECK(both > 0.5 * uvs.size());
    CHECK(only_one <= 0.01 * uvs.size());
    CHECK(worst_landing < 0.02);  // the polynomials' own error at degree 7 (README: up to 13 um)
    CHECK(std::abs(e_exact / brute - 1) < 0.01);
    CHECK(std::abs(e_poly / brute - 1) < 0.01);
  }
  const double direction[2] = {0.8, 0.7}, uv[2] = {0, 0};
  CHECK_THROWS_WITH(exact.trace_light(direction, 0, uv, 550), Catch::Contains("dx^2 + dy^2 >= 1"));
}

TEST_CASE("bad sample inputs are clear errors, a lens without a stop too", "[sampling]") {
  const CompiledLens c = compile_lens(lens_file("double_gauss_50mm.json"));
  const ApertureSampler poly(c);
  const double sensor[2] = {1, 2}, outside[2] = {0.8, 0.7}, inside[2] = {0.1, 0.2}, nan_point[2] = {NAN, 0};
  CHECK_THROWS_WITH(poly.sample(sensor, outside, 550),
                    Catch::Contains("outside the unit disc") && Catch::Contains("0.8"));
  CHECK_THROWS_WITH(poly.sample(nan_point, inside, 550), Catch::Contains("not finite"));
  CHECK_THROWS_WITH(poly.sample(sensor, inside, 550, 0), Catch::Contains("stop scale 0"));
  CHECK_THROWS_WITH(poly.sample(sensor, inside, -1), Catch::Contains("wavelength -1"));
  CompiledLens no_stop = c;
  for (Aperture& a : no_stop.apertures) a.stop = false;
  CHECK_THROWS_WITH(ApertureSampler{no_stop}, Catch::Contains("aperture stop"));
  // A point no ray reaches (far outside the image circle) is a weight of 0 with
  // its reason, not an error.
  const double far[2] = {400, 0};
  const ApertureSample s = poly.sample(far, inside, 550);
  CHECK_FALSE(s.valid);
  CHECK(s.weight == 0);
  CHECK(describe(s.status, s.surface) != "converged");
}

TEST_CASE("an obscured stop blocks the stop points inside its disc, exact and polynomial alike", "[sampling]") {
  // The double Gauss with a disc of 40 % of the stop's radius on its stop: wide open the stop
  // points with |(u, v)| < 0.4 are blocked, stopped down to 0.8 those with |(u, v)| < 0.5.
  Lens lens = lens_file("double_gauss_50mm.json");
  std::size_t stop = 0;
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i)
    if (lens.surfaces[i].stop) stop = i;
  lens.surfaces[stop].obscuration = 0.4 * lens.surfaces[stop].semi_diameter;
  CompileOptions o;
  o.degree = 7;
  const CompiledLens c = compile_lens(lens, o);
  const ApertureSampler poly(c);
  const ExactApertureSampler exact(lens, c);
  const double sensor[2] = {0, 0};
  int inside = 0, outside = 0;
  for (double scale : {1.0, 0.8})
    for (const auto& uv : stop_points(24)) {
      const double rho = std::hypot(uv[0], uv[1]), edge = 0.4 / scale;
      if (std::abs(rho - edge) < 0.01) continue;  // the disc's edge, within Newton's tolerance
      const ApertureSample p = poly.sample(sensor, uv.data(), c.wavelength_nm, scale);
      const ApertureSample e = exact.sample(sensor, uv.data(), c.wavelength_nm, scale);
      CAPTURE(scale, uv[0], uv[1], describe(p.status, p.surface), describe(e.status, e.surface));
      if (rho < edge) {
        ++inside;
        CHECK_FALSE(p.valid);
        CHECK(p.status == SampleStatus::rim);
        CHECK(p.surface == static_cast<int>(stop));
        CHECK(p.weight == 0);
        CHECK_FALSE(e.valid);
        CHECK(e.status == SampleStatus::rim);
        CHECK(e.surface == static_cast<int>(stop));
      } else {
        ++outside;
        CHECK(p.valid);
        CHECK(e.valid);
        CHECK(p.weight == Approx(e.weight).epsilon(1e-2));  // the degree-7 polynomials' own error
      }
    }
  CHECK(inside > 50);
  CHECK(outside > 200);
}
