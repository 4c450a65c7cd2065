// Fitted systems (compile --fit): the least-squares core recovers known polynomials exactly, a
// fit beats the Taylor expansion of the same degree on the standard rays (which it never trains
// on), fits are deterministic per seed, the blob keeps their domain for both readers, and the
// reported training and test errors are different numbers. The [cli] cases run the real binary.
#include "compile/fit.h"

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "base/error.h"
#include "compile/compiler.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "compile/ray_aiming.h"
#include "compile/ray_set.h"
#include "emit/blob.h"

// The renderers' reader, compiled into this test (static, so it cannot clash with the library's).
#define POLYOPT_BLOB_IMPLEMENTATION
#define POLYOPT_BLOB_STATIC
#include "polyopt_blob.h"

using namespace polyopt;

namespace {

Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }

CompiledLens compile(const Lens& lens, int degree, bool fit, CompileOptions o = {}) {
  o.degree = degree;
  o.fit = fit;
  return compile_lens(lens, o);
}

Accuracy standard_accuracy(const Lens& lens, const CompiledLens& c, const RaySetOptions& ro) {
  return cpu_accuracy(lens, c, standard_rays(lens, ro));
}
Accuracy standard_accuracy(const Lens& lens, const CompiledLens& c) {
  return standard_accuracy(lens, c, ray_set_options_for(c, 2000));
}

/// A polynomial as a map from its exponents (num_vars of them) to its coefficient.
using Terms = std::map<std::vector<int>, double>;
Terms terms_of(const SparsePoly& p) {
  Terms t;
  for (std::size_t k = 0; k < p.num_terms(); ++k) {
    const std::vector<int> e(p.term_exponents(k), p.term_exponents(k) + p.num_vars);
    t[e] += p.coefficients[k];
  }
  return t;
}
SparsePoly poly_of(int num_vars, const Terms& terms) {
  SparsePoly p;
  p.num_vars = num_vars;
  for (const auto& [e, c] : terms) {
    p.coefficients.push_back(c);
    for (int v : e) p.exponents.push_back(static_cast<std::uint8_t>(v));
  }
  return p;
}

std::string exponent_text(const std::vector<int>& e) {
  std::string s;
  for (int v : e) s += (s.empty() ? "" : " ") + std::to_string(v);
  return s;
}

/// The largest |monomial| with exponents `e` over a box of half-widths `half`.
double monomial_bound(const std::vector<int>& e, const std::vector<double>& half) {
  double m = 1;
  for (std::size_t v = 0; v < e.size(); ++v) m *= std::pow(half[v], e[v]);
  return m;
}

/// Checks that `fitted` has the coefficients of `truth` to `tolerance` relative, and that every
/// other term contributes less than `tolerance` times the truth's largest term over the box.
void check_recovers(const SparsePoly& fitted, const Terms& truth, const std::vector<double>& half, double tolerance) {
  const Terms got = terms_of(fitted);
  double scale = 0;
  for (const auto& [e, c] : truth) scale = std::max(scale, std::abs(c) * monomial_bound(e, half));
  for (const auto& [e, c] : truth) {
    const auto it = got.find(e);
    INFO("term " << exponent_text(e) << ": true " << c);
    REQUIRE(it != got.end());
    CAPTURE(it->second);
    CHECK(std::abs(it->second - c) <= tolerance * std::abs(c));
  }
  for (const auto& [e, c] : got) {
    if (truth.count(e)) continue;
    INFO("spurious term " << exponent_text(e) << ": " << c);
    CHECK(std::abs(c) * monomial_bound(e, half) <= tolerance * scale);
  }
}

std::vector<std::vector<int>> exponents_of(const Terms& t) {
  std::vector<std::vector<int>> e;
  for (const auto& [k, c] : t) e.push_back(k);
  return e;
}

}  // namespace

// --- 1. The least-squares core ----------------------------------------------------------------

TEST_CASE("fit: the parity core recovers a known x-like polynomial term by term", "[fit]") {
  // Odd in (x, dx), even in (y, dy), degree <= 5: what x' of a lens with two mirror planes is.
  const Terms truth = {
      {{1, 0, 0, 0}, 0.02}, {{0, 0, 1, 0}, 48.0}, {{3, 0, 0, 0}, -1.5e-4}, {{1, 2, 0, 0}, 2.5e-4},
      {{2, 0, 1, 0}, 0.75}, {{0, 1, 1, 1}, -3.0}, {{2, 0, 1, 2}, 4.0},
  };
  const std::vector<double> half = {10, 10, 0.3, 0.3};
  const SparsePoly p = poly_of(4, truth);
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> pos(-half[0], half[0]), dir(-half[2], half[2]);
  std::vector<std::array<double, 5>> inputs;
  std::vector<double> values;
  for (int i = 0; i < 600; ++i) {
    const std::array<double, 5> in{pos(rng), pos(rng), dir(rng), dir(rng), 0};
    inputs.push_back(in);
    values.push_back(p.evaluate(in.data()));
  }

  SECTION("every basis function") {
    const SparsePoly fitted = fit_parity_polynomial(inputs, values, 5, 4, 1, 0);
    CHECK(fitted.num_vars == 4);
    CHECK(fitted.max_degree() <= 5);
    // Only monomials of the parity asked for.
    for (std::size_t t = 0; t < fitted.num_terms(); ++t) {
      const auto* e = fitted.term_exponents(t);
      CHECK((e[0] + e[2]) % 2 == 1);
      CHECK((e[1] + e[3]) % 2 == 0);
    }
    check_recovers(fitted, truth, half, 1e-9);
  }
  SECTION("greedy selection of as many terms as the truth has picks exactly those") {
    const SparsePoly fitted = fit_parity_polynomial(inputs, values, 5, 4, 1, 0, static_cast<int>(truth.size()));
    CHECK(exponents_of(terms_of(fitted)) == exponents_of(truth));
    check_recovers(fitted, truth, half, 1e-9);
  }
  SECTION("a scalar even in both (the transmittance's parity)") {
    const Terms even = {
        {{0, 0, 0, 0}, 0.92}, {{2, 0, 0, 0}, -1e-3}, {{0, 0, 0, 2}, -0.3}, {{1, 1, 1, 1}, 0.05}, {{0, 2, 2, 0}, 2e-3}};
    const SparsePoly q = poly_of(4, even);
    std::vector<double> v;
    for (const auto& in : inputs) v.push_back(q.evaluate(in.data()));
    check_recovers(fit_parity_polynomial(inputs, v, 4, 4, 0, 0), even, half, 1e-9);
  }
}

TEST_CASE("fit: the symmetric core recovers known invariant polynomials a and b", "[fit]") {
  // (fx, fy) = a (x, y) + b (dx, dy), exponents (rho, mu, nu); ray degree 2 (i + j + k) <= 4.
  const Terms a = {{{0, 0, 0}, 0.5}, {{1, 0, 0}, 2e-3}, {{0, 0, 1}, 0.2}, {{0, 1, 0}, 20.0}, {{1, 1, 0}, 0.05}};
  const Terms b = {{{0, 0, 0}, 48.0}, {{1, 0, 0}, 0.05}, {{0, 1, 0}, 100.0}, {{0, 0, 2}, 0.5}};
  const SparsePoly pa = poly_of(3, a), pb = poly_of(3, b);
  // The invariants' scales in the box x, y in [-12, 12], dx, dy in [-0.25, 0.25].
  const std::vector<double> half = {2 * 144.0, 2 * 0.0625, 2 * 12 * 0.25};
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> pos(-12, 12), dir(-0.25, 0.25);
  std::vector<std::array<double, 5>> inputs;
  std::vector<std::array<double, 2>> values;
  for (int i = 0; i < 500; ++i) {
    const std::array<double, 5> in{pos(rng), pos(rng), dir(rng), dir(rng), 0};
    const double inv[3] = {in[0] * in[0] + in[1] * in[1], in[2] * in[2] + in[3] * in[3], in[0] * in[2] + in[1] * in[3]};
    const double va = pa.evaluate(inv), vb = pb.evaluate(inv);
    inputs.push_back(in);
    values.push_back({va * in[0] + vb * in[2], va * in[1] + vb * in[3]});
  }
  SECTION("every basis function") {
    const RadialPair fitted = fit_radial_pair(inputs, values, 5, false);
    CHECK(fitted.a.num_vars == 3);
    CHECK(fitted.b.num_vars == 3);
    {
      INFO("a");
      check_recovers(fitted.a, a, half, 1e-9);
    }
    {
      INFO("b");
      check_recovers(fitted.b, b, half, 1e-9);
    }
  }
  SECTION("greedy selection: nested, never worse with more terms, exact with all of them") {
    // Monomials of the non-negative invariants rho and mu are strongly correlated, so a greedy
    // choice of as many terms as the truth has need not find the truth (it does not here); what
    // holds is that each step can only lower the residual, and that the whole basis is exact.
    auto residual = [&](const RadialPair& f) {
      double sum = 0;
      for (std::size_t i = 0; i < inputs.size(); ++i) {
        const auto& in = inputs[i];
        const double inv[3] = {in[0] * in[0] + in[1] * in[1], in[2] * in[2] + in[3] * in[3],
                               in[0] * in[2] + in[1] * in[3]};
        const double va = f.a.evaluate(inv), vb = f.b.evaluate(inv);
        sum +=
            std::pow(va * in[0] + vb * in[2] - values[i][0], 2) + std::pow(va * in[1] + vb * in[3] - values[i][1], 2);
      }
      return std::sqrt(sum / static_cast<double>(inputs.size()));
    };
    const int basis = 2 * 10;  // a and b over the 10 invariant monomials of ray degree <= 4
    double previous = INFINITY;
    for (int k = 1; k <= basis; ++k) {
      const RadialPair f = fit_radial_pair(inputs, values, 5, false, k);
      const double r = residual(f);
      CAPTURE(k, r, previous);
      CHECK(f.a.num_terms() + f.b.num_terms() <= static_cast<std::size_t>(k));
      CHECK(r <= previous * (1 + 1e-9) + 1e-12);
      previous = r;
    }
    CHECK(previous < 1e-9);
    check_recovers(fit_radial_pair(inputs, values, 5, false, basis).a, a, half, 1e-9);
  }
}

TEST_CASE("fit: the parity basis holds nothing of the other parity", "[fit]") {
  // A y-like polynomial (even in x, odd in y) has no component in the x-like basis.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> pos(-5, 5), dir(-0.2, 0.2);
  std::vector<std::array<double, 5>> inputs;
  std::vector<double> values;
  for (int i = 0; i < 400; ++i) {
    const std::array<double, 5> in{pos(rng), pos(rng), dir(rng), dir(rng), 0};
    inputs.push_back(in);
    values.push_back(2 * in[1] + 30 * in[3] + 0.01 * in[0] * in[0] * in[1]);
  }
  // Symmetric sampling would make the fit exactly zero; on random rays it is the least-squares
  // projection, which is small but not zero. Mirror every ray in x so the projection vanishes.
  const std::size_t n = inputs.size();
  for (std::size_t i = 0; i < n; ++i) {
    std::array<double, 5> m = inputs[i];
    m[0] = -m[0];
    m[2] = -m[2];
    inputs.push_back(m);
    values.push_back(values[i]);
  }
  const SparsePoly fitted = fit_parity_polynomial(inputs, values, 3, 4, 1, 0);
  double largest = 0;
  for (double c : fitted.coefficients) largest = std::max(largest, std::abs(c));
  CAPTURE(largest);
  CHECK(largest < 1e-9);
}

// --- 2. A corpus lens against its Taylor expansion --------------------------------------------

TEST_CASE("fit: the double Gauss at degree 7 beats its Taylor expansion three times over", "[fit]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.train_rays = 20000;
  const CompiledLens fit = compile(lens, 7, true, o);
  const CompiledLens taylor = compile(lens, 7, false);
  CHECK(fit.domain.fitted);
  CHECK_FALSE(taylor.domain.fitted);
  CHECK(fit.fit.symmetric);
  CHECK(fit.fit.train_rays >= static_cast<std::size_t>(o.train_rays));
  CHECK(fit.fit.traced_rays >= fit.fit.train_rays);
  CHECK(std::isfinite(fit.fit.train_rms_um));

  const Accuracy af = standard_accuracy(lens, fit), at = standard_accuracy(lens, taylor);
  CAPTURE(af.inner.rms_position_um, at.inner.rms_position_um, af.vignetting_agreement);
  REQUIRE(af.inner.rays > 100);
  CHECK(af.inner.rms_position_um <= at.inner.rms_position_um / 3);
  CHECK(af.vignetting_agreement >= 0.995);

  // The domain holds every standard ray the lens passes, over the whole field (0-100 %).
  const RaySet set = standard_rays(lens, ray_set_options_for(fit, 2000));
  const ExactReference reference = exact_reference(lens, fit);
  std::size_t passing = 0, outside = 0;
  double max_field = 0;
  for (std::size_t i = 0; i < set.rays.size(); ++i) {
    const RayIn& r = set.rays[i];
    if (!trace_exact(reference.lens, r, reference.options).valid()) continue;
    ++passing;
    max_field = std::max(max_field, set.field[i]);
    if (!in_domain(fit, r)) {
      ++outside;
      UNSCOPED_INFO("outside: " << r.x << " " << r.y << " " << r.dx << " " << r.dy << " at field " << set.field[i]);
    }
  }
  CAPTURE(passing, max_field, fit.domain.describe(4));
  CHECK(max_field > 0.99);
  CHECK(outside == 0);
}

// The domain spans the wavelengths the training rays were drawn from (400-700 nm), not only the
// extremes drawn: otherwise every standard ray at 400 or 700 nm would lie outside it, eval would
// warn of them and a renderer asking polyopt_blob_in_domain would reject them.
TEST_CASE("fit: a spectral fit's domain holds the standard rays it passes, at every wavelength", "[fit]") {
  const Lens lens = lens_file("achromat.json");
  CompileOptions o;
  o.spectral = true;
  o.train_rays = 3000;
  const CompiledLens c = compile(lens, 5, true, o);
  const RaySet set = standard_rays(lens, ray_set_options_for(c, 1000));
  const ExactReference reference = exact_reference(lens, c);
  std::size_t passing = 0, outside = 0;
  for (const RayIn& r : set.rays) {
    if (!trace_exact(reference.lens, r, reference.options).valid()) continue;
    ++passing;
    outside += !in_domain(c, r);
  }
  CAPTURE(passing, c.domain.describe(5));
  REQUIRE(passing > 100);
  CHECK(outside == 0);
}

// --- 3. Determinism ---------------------------------------------------------------------------

TEST_CASE("fit: the same seed gives the same blob, another seed another", "[fit]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.train_rays = 3000;
  o.seed = 11;
  const std::string one = write_blob(compile(lens, 5, true, o));
  const std::string two = write_blob(compile(lens, 5, true, o));
  o.seed = 12;
  const std::string other = write_blob(compile(lens, 5, true, o));
  CHECK(one == two);
  CHECK(one != other);
}

// --- 4. The blob keeps the domain -------------------------------------------------------------

TEST_CASE("fit: the blob keeps a fit's domain, and the C reader tests it as InputDomain does", "[fit][blob]") {
  CompileOptions spectral;
  spectral.spectral = true;
  spectral.train_rays = 3000;
  struct Config {
    const char* lens;
    CompileOptions options;
  };
  CompileOptions mono;
  mono.train_rays = 3000;
  for (const Config& config : {Config{"double_gauss_50mm.json", mono}, Config{"achromat.json", spectral}}) {
    INFO(config.lens);
    const Lens lens = lens_file(config.lens);
    const CompiledLens c = compile(lens, 5, true, config.options);
    REQUIRE(c.domain.fitted);
    REQUIRE(c.input.pupil_angle);  // a forward fit: the domain is in the pupil and angle variables
    const std::string bytes = write_blob(c);
    const CompiledLens back = read_blob(bytes, "lens.poly");
    CHECK(back.domain.fitted);
    for (int v = 0; v < c.num_vars; ++v) {  // the blob stores the variables the lens has
      CAPTURE(v);
      CHECK(back.domain.lo[v] == c.domain.lo[v]);
      CHECK(back.domain.hi[v] == c.domain.hi[v]);
    }
    for (int v = 0; v < c.num_vars; ++v) CHECK(c.domain.lo[v] < c.domain.hi[v]);

    polyopt_blob blob;
    char message[POLYOPT_BLOB_MESSAGE_SIZE];
    REQUIRE(polyopt_blob_read(bytes.data(), bytes.size(), &blob, message, sizeof message) == POLYOPT_BLOB_OK);
    CHECK(blob.fitted == 1);
    // Rays over a box twice the domain's, so about as many fall outside as inside; and rays on
    // the domain's corners, which are inside.
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    int inside = 0, outside = 0;
    for (int i = 0; i < 3000; ++i) {
      double v[5], in[5];
      for (int k = 0; k < 5; ++k) {
        const double mid = (c.domain.lo[k] + c.domain.hi[k]) / 2, half = (c.domain.hi[k] - c.domain.lo[k]) / 2;
        const bool corner = i < 16 && k < 4;
        // (the corners a hair inside, as the change of variables and back rounds)
        v[k] = corner ? (i >> k & 1 ? c.domain.hi[k] : c.domain.lo[k]) * (1 - 1e-12)
                      : mid + (i % 2 ? 0.7 : 1.6) * half * u(rng);
        in[k] = v[k];
      }
      // The domain is in the fit's variables (InputVariables): the ray that has them.
      c.input.to_ray(in);
      if (!(in[2] * in[2] + in[3] * in[3] < 1)) continue;
      // The wavelength as a ray has it; the variable is lambda - lambda0, as eval computes it.
      in[4] = c.wavelength_nm + v[4];
      v[4] = in[4] - c.wavelength_nm;
      const bool expected = in_domain(c, RayIn{in[0], in[1], in[2], in[3], in[4]});
      INFO("ray " << i << ": " << v[0] << " " << v[1] << " " << v[2] << " " << v[3] << " " << v[4]);
      if (i < 16 && (i % 2 || c.num_vars == 4)) CHECK(expected);
      REQUIRE(polyopt_blob_in_domain(&blob, in) == (expected ? 1 : 0));
      (expected ? inside : outside) += 1;
      // And the C reader evaluates the fitted polynomials as the library does.
      if (i % 10 == 1) {
        double out[4], t;
        const int passes = polyopt_blob_eval(&blob, in, out, &t);
        const TraceResult ref = evaluate_compiled(c, RayIn{in[0], in[1], in[2], in[3], in[4]});
        CHECK(passes == (ref.valid() ? 1 : 0));
        if (passes && ref.valid()) {
          CHECK(out[0] == Approx(ref.x).margin(1e-9));
          CHECK(out[1] == Approx(ref.y).margin(1e-9));
          CHECK(t == Approx(ref.transmittance).margin(1e-12));
        }
      }
    }
    CHECK(inside > 300);
    CHECK(outside > 300);
    polyopt_blob_free(&blob);
  }

  // A Taylor expansion has no box: the blob says so and both readers take every ray.
  const CompiledLens taylor = compile(lens_file("double_gauss_50mm.json"), 5, false);
  const std::string bytes = write_blob(taylor);
  CHECK_FALSE(read_blob(bytes, "lens.poly").domain.fitted);
  polyopt_blob blob;
  REQUIRE(polyopt_blob_read(bytes.data(), bytes.size(), &blob, nullptr, 0) == POLYOPT_BLOB_OK);
  CHECK(blob.fitted == 0);
  const double far[5] = {1e6, -1e6, 0.99, 0, 5000};
  CHECK(polyopt_blob_in_domain(&blob, far) == 1);
  CHECK(taylor.domain.contains(far, 4));
  polyopt_blob_free(&blob);
}

// --- 4b. The fit's variables -------------------------------------------------------------------

TEST_CASE("fit: the pupil and angle variables invert, and fit a retrofocus wide angle far better than the ray's",
          "[fit]") {
  InputVariables input;
  input.pupil_angle = true;
  input.pupil_mm = 9.5;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> pos(-20, 20), dir(-0.7, 0.7);
  for (int i = 0; i < 200; ++i) {
    const double ray[4] = {pos(rng), pos(rng), i == 0 ? 1e-6 : dir(rng), i == 0 ? -2e-6 : dir(rng)};
    double v[4] = {ray[0], ray[1], ray[2], ray[3]};
    input.apply(v);
    // The angle from the axis, and the crossing with the pupil plane, by their definitions.
    const double s = std::hypot(ray[2], ray[3]), dz = std::sqrt(1 - s * s);
    CHECK(std::hypot(v[2], v[3]) == Approx(std::asin(s)).epsilon(1e-12));
    CHECK(v[0] == Approx(ray[0] + 9.5 * ray[2] / dz).epsilon(1e-12));
    input.to_ray(v);
    for (int k = 0; k < 4; ++k) CHECK(v[k] == Approx(ray[k]).epsilon(1e-12).margin(1e-12));
  }

  // The 35 mm retrofocus at degree 7: the same rays, the same basis, only the variables differ.
  // (On a fisheye's whole image, out to 77-90 deg, neither set reaches 1 um: docs/fitting.md.)
  const Lens lens = lens_file("retrofocus_35mm.json");
  CompileOptions o;
  o.train_rays = 4000;
  const CompiledLens pupil = compile(lens, 7, true, o);
  o.fit_variables = FitVariables::ray;
  const CompiledLens ray = compile(lens, 7, true, o);
  CHECK(pupil.input.pupil_angle);
  CHECK_FALSE(ray.input.pupil_angle);
  const double pupil_um = standard_accuracy(lens, pupil).inner.rms_position_um;
  const double ray_um = standard_accuracy(lens, ray).inner.rms_position_um;
  CAPTURE(pupil_um, ray_um);
  CHECK(pupil_um * 2 < ray_um);
}

TEST_CASE("fit: the rim stretch inverts, fixes the rim, and is a fit's option to refuse when out of range", "[fit]") {
  InputVariables input;
  input.pupil_angle = true;
  input.pupil_mm = 4;
  input.rim_stretch = 0.4;
  input.rim_mm = 12;
  std::mt19937_64 rng(9);
  // Rays whose pupil positions lie within the rim (below 10 mm from the axis).
  std::uniform_real_distribution<double> pos(-5, 5), dir(-0.4, 0.4);
  double last_radius = -1;
  for (int i = 0; i < 200; ++i) {
    const double ray[4] = {pos(rng), pos(rng), dir(rng), dir(rng)};
    double v[4] = {ray[0], ray[1], ray[2], ray[3]};
    input.apply(v);
    input.to_ray(v);
    for (int k = 0; k < 4; ++k) CHECK(v[k] == Approx(ray[k]).epsilon(1e-12).margin(1e-12));
  }
  // On (x~, y~): the squared radius q a^2 goes to t a^2 with q = (1 + b) t - b t^2, so the rim
  // stays where it is, the centre is scaled by 1 / sqrt(1 + b), and the radius only grows.
  for (double r = 0; r <= 12; r += 0.25) {
    double v[2] = {0.6 * r, -0.8 * r};
    input.stretch(v);
    const double t = (v[0] * v[0] + v[1] * v[1]) / 144, q = r * r / 144;
    CHECK((1.4 * t - 0.4 * t * t) == Approx(q).margin(1e-14));
    CHECK(std::hypot(v[0], v[1]) > last_radius);
    last_radius = std::hypot(v[0], v[1]);
  }
  CHECK(last_radius == Approx(12).epsilon(1e-14));
  CHECK(input.stretch_factor(0) == Approx(1 / std::sqrt(1.4)).epsilon(1e-15));
  // Past the domain it stays finite.
  CHECK(std::isfinite(input.stretch_factor(50)));

  // A fit with it: the stretch ends at the rim of the domain of the rays that pass, and the
  // blob keeps it; out of range, or where the variables are not the pupil's, it is an error.
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.train_rays = 3000;
  o.fit_rim_stretch = 0.4;
  const CompiledLens c = compile(lens, 5, true, o);
  REQUIRE(c.input.stretched());
  CHECK(c.input.rim_stretch == 0.4);
  CHECK(c.input.rim_mm > 0);
  CHECK(c.domain.hi[0] <= c.input.rim_mm * (1 + 1e-12));
  CHECK(c.domain.hi[0] > 0.9 * c.input.rim_mm);
  const CompiledLens back = read_blob(write_blob(c), "c.poly");
  CHECK(back.input.rim_stretch == c.input.rim_stretch);
  CHECK(back.input.rim_mm == c.input.rim_mm);
  for (double b : {1.0, -0.1, 1.5}) {
    CompileOptions bad = o;
    bad.fit_rim_stretch = b;
    INFO("stretch " << b);
    CHECK_THROWS_WITH(compile(lens, 5, true, bad), Catch::Contains("--fit-rim-stretch") && Catch::Contains("[0, 1)"));
  }
  CompileOptions reverse = o;
  reverse.reverse = true;
  CHECK_THROWS_WITH(compile(lens, 5, true, reverse),
                    Catch::Contains("--fit-rim-stretch") && Catch::Contains("reverse"));
}

TEST_CASE("fit: the positions are taken on the plane the real chief rays cross nearest the axis", "[fit]") {
  for (const char* name : {"fisheye.json", "retrofocus_35mm.json"}) {
    INFO(name);
    const Lens lens = lens_file(name);
    CompileOptions o;
    o.train_rays = 2000;
    const CompiledLens c = compile(lens, 3, true, o);
    REQUIRE(c.input.pupil_angle);
    // The chief rays of the standard set (those through the stop centre), and how far from the
    // axis they cross the plane z after the first vertex, summed in squares.
    const StopTracer stop(lens);
    std::vector<RayIn> chiefs;
    for (const RayIn& r : standard_rays(lens, ray_set_options_for(c, 300)).rays) {
      const auto p = stop(r);
      if (std::hypot(p[0], p[1]) < 1e-6) chiefs.push_back(r);
    }
    REQUIRE(chiefs.size() > 10);
    auto spread = [&](double z) {
      double sum = 0;
      for (const RayIn& r : chiefs) {
        const double dz = std::sqrt(1 - r.dx * r.dx - r.dy * r.dy);
        sum += std::pow(r.x + z * r.dx / dz, 2) + std::pow(r.y + z * r.dy / dz, 2);
      }
      return sum;
    };
    const double z = c.input.pupil_mm;
    CHECK(spread(z) < spread(z - 0.01));
    CHECK(spread(z) < spread(z + 0.01));
    const double paraxial_pupil = paraxial(lens, lens.wavelength_nm).y.entrance_pupil;
    CHECK(spread(z) <= spread(paraxial_pupil));
    // A fisheye's real pupil moves forward with the field: well before the paraxial one.
    if (std::string(name) == "fisheye.json") CHECK(z < paraxial_pupil - 1);
    // --fit-pupil-mm puts the plane elsewhere: the blob keeps it, and the fit is made on it (its
    // evaluation agrees with the exact tracer as well as the default's within a factor).
    CompileOptions moved = o;
    moved.fit_pupil_mm = z + 1.5;
    const CompiledLens m = compile(lens, 3, true, moved);
    CHECK(m.input.pupil_mm == z + 1.5);
    CHECK(read_blob(write_blob(m), "m.poly").input.pupil_mm == z + 1.5);
    CHECK(m.fit.train_rms_um < 10 * c.fit.train_rms_um);
    CHECK(m.fit.train_rms_um != c.fit.train_rms_um);
  }
}

// --- 5. Other kinds of lens -------------------------------------------------------------------

TEST_CASE("fit: a cylindrical lens is fitted in the parity basis and beats its Taylor expansion", "[fit]") {
  const Lens lens = lens_file("anamorphic.json");
  CompileOptions o;
  o.train_rays = 8000;
  const CompiledLens fit = compile(lens, 5, true, o);
  const CompiledLens taylor = compile(lens, 5, false);
  CHECK_FALSE(fit.fit.symmetric);
  CHECK(fit.domain.fitted);
  const Accuracy af = standard_accuracy(lens, fit), at = standard_accuracy(lens, taylor);
  CAPTURE(af.inner.rms_position_um, at.inner.rms_position_um, af.all.rms_position_um, at.all.rms_position_um);
  REQUIRE(af.all.rays > 100);
  CHECK(af.inner.rms_position_um < at.inner.rms_position_um);
  CHECK(af.all.rms_position_um < at.all.rms_position_um);
  CHECK(af.vignetting_agreement >= 0.995);
}

TEST_CASE("fit: a spectral fit of the achromat holds at 450 and 650 nm", "[fit]") {
  const Lens lens = lens_file("achromat.json");
  CompileOptions o;
  o.spectral = true;
  o.train_rays = 8000;
  const CompiledLens fit = compile(lens, 5, true, o);
  const CompiledLens taylor = compile(lens, 5, false, o);
  REQUIRE(fit.num_vars == 5);
  CHECK(fit.fit.symmetric);
  for (double lambda : {450.0, 650.0}) {
    INFO(lambda << " nm");
    // The standard rays aimed at this wavelength.
    RaySetOptions ro = ray_set_options_for(fit, 1000);
    ro.spectral = false;
    ro.wavelength_nm = lambda;
    const Accuracy af = standard_accuracy(lens, fit, ro), at = standard_accuracy(lens, taylor, ro);
    // What the wavelength does to the image: the same rays traced at lambda0, against lambda.
    const RaySet set = standard_rays(lens, ro);
    const ExactReference reference = exact_reference(lens, fit);
    double shift2 = 0;
    std::size_t n = 0;
    for (RayIn r : set.rays) {
      const TraceResult at_lambda = trace_exact(reference.lens, r, reference.options);
      r.lambda_nm = fit.wavelength_nm;
      const TraceResult at_lambda0 = trace_exact(reference.lens, r, reference.options);
      if (!at_lambda.valid() || !at_lambda0.valid()) continue;
      shift2 += std::pow(at_lambda.x - at_lambda0.x, 2) + std::pow(at_lambda.y - at_lambda0.y, 2);
      ++n;
    }
    REQUIRE(n > 100);
    const double chromatic_um = 1000 * std::sqrt(shift2 / static_cast<double>(n));
    CAPTURE(af.all.rms_position_um, at.all.rms_position_um, chromatic_um);
    REQUIRE(af.all.rays > 100);
    CHECK(af.all.rms_position_um < at.all.rms_position_um);
    // The fit carries the dispersion: its error is a small part of what the wavelength moves.
    CHECK(af.all.rms_position_um < chromatic_um / 10);
    CHECK(af.vignetting_agreement >= 0.995);
  }
}

TEST_CASE("fit: a reverse fit of the double Gauss beats the reverse Taylor expansion", "[fit]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.reverse = true;
  o.train_rays = 8000;
  const CompiledLens fit = compile(lens, 5, true, o);
  const CompiledLens taylor = compile(lens, 5, false, o);
  CHECK(fit.reverse);
  CHECK(fit.domain.fitted);
  const Accuracy af = standard_accuracy(lens, fit), at = standard_accuracy(lens, taylor);
  CAPTURE(af.inner.rms_position_um, at.inner.rms_position_um, af.all.rms_position_um, at.all.rms_position_um);
  REQUIRE(af.all.rays > 100);
  CHECK(af.inner.rms_position_um < at.inner.rms_position_um);
  CHECK(af.all.rms_position_um < at.all.rms_position_um);
  CHECK(af.vignetting_agreement >= 0.995);
}

// --- 6. Training and test errors apart --------------------------------------------------------

TEST_CASE("fit: with few training rays the training error is well below the test error", "[fit]") {
  // 200 rays for the 40 unknowns of x' (general form at degree 5), over a handful of field
  // points: the fit follows those rays more closely than the lens elsewhere. If the training
  // error were measured on the standard rays (or the other way round) the two would be equal.
  const Lens lens = lens_file("anamorphic.json");
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    CompileOptions o;
    o.train_rays = 200;
    o.seed = seed;
    const CompiledLens c = compile(lens, 5, true, o);
    const Accuracy a = standard_accuracy(lens, c);
    CAPTURE(seed, c.fit.train_rays, c.fit.train_rms_um, a.all.rms_position_um, a.inner.rms_position_um);
    REQUIRE(std::isfinite(c.fit.train_rms_um));
    CHECK(c.fit.train_rms_um * 1.4 < a.all.rms_position_um);
  }
}

TEST_CASE("fit: too few passing rays for the unknowns is an error that says so", "[fit]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.train_rays = 20;
  try {
    compile(lens, 7, true, o);
    FAIL("no error for 20 training rays at degree 7");
  } catch (const Error& e) {
    CHECK(e.where() == "--fit");
    CHECK_THAT(std::string(e.what()), Catch::Contains("too few for 40 unknowns at degree 7"));
  }
}

// --- 7. The command line ----------------------------------------------------------------------

#ifdef POLYOPT_BINARY
namespace {

namespace fs = std::filesystem;

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

/// A fresh directory under /tmp, removed at the end of the test.
struct Scratch {
  std::string path;
  Scratch() {
    char name[] = "/tmp/polyopt_fit_XXXXXX";
    REQUIRE(::mkdtemp(name) != nullptr);
    path = name;
  }
  ~Scratch() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
  std::string operator/(const std::string& name) const { return path + "/" + name; }
};

struct Run {
  int status = -1;
  std::string out, err;
};

/// Runs `polyopt ARGS` in `dir`, capturing stdout, stderr and the exit status.
Run run_polyopt(const Scratch& dir, const std::string& args) {
  const std::string out = dir / ".stdout", err = dir / ".stderr";
  const std::string command = "cd " + quoted(dir.path) + " && " + quoted(POLYOPT_BINARY) + " " + args + " >" +
                              quoted(out) + " 2>" + quoted(err) + " </dev/null";
  const int rc = std::system(command.c_str());
  Run r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

std::string lens_path(const std::string& name) { return quoted(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }

}  // namespace

TEST_CASE("fit cli: compile --fit --json reports the method and the two errors apart", "[fit][cli]") {
  Scratch dir;
  const Run r = run_polyopt(dir, "compile " + lens_path("double_gauss_50mm.json") + " --fit --degree 5 --json -o .");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  CHECK(j.at("method") == "fit");
  CHECK(j.at("degree") == 5);
  REQUIRE(j.at("train_rms_um").is_number());
  CHECK(j.at("train_rms_um").get<double>() > 0);
  const auto& test = j.at("test_rms_um");
  REQUIRE(test.at("0-80%").is_number());
  REQUIRE(test.at("80-100%").is_number());
  CHECK(test.at("0-80%").get<double>() == j.at("accuracy").at("field_0_80").at("rms_position_error_um").get<double>());
  CHECK(test.at("80-100%").get<double>() ==
        j.at("accuracy").at("zones").at("80-100%").at("rms_position_error_um").get<double>());
  CHECK(j.at("train_rays").get<std::size_t>() >= 20000);
  // The blob written is the fit, with its domain.
  const CompiledLens stored = load_blob(dir / "double_gauss_50mm.poly");
  CHECK(stored.domain.fitted);
  CHECK(j.at("domain").at("lo").size() == 4);
  for (int v = 0; v < 4; ++v) {
    CHECK(j.at("domain").at("lo")[v].get<double>() == stored.domain.lo[v]);
    CHECK(j.at("domain").at("hi")[v].get<double>() == stored.domain.hi[v]);
  }

  // A Taylor compile says so and has no training error.
  const Run t = run_polyopt(dir, "compile " + lens_path("double_gauss_50mm.json") + " --degree 5 --json -o .");
  REQUIRE(t.status == 0);
  const nlohmann::json tj = nlohmann::json::parse(t.out);
  CHECK(tj.at("method") == "taylor");
  CHECK(tj.at("train_rms_um").is_null());
  CHECK_FALSE(tj.contains("domain"));
}

TEST_CASE("fit cli: the training error on the command line is not the test error", "[fit][cli]") {
  Scratch dir;
  const Run r = run_polyopt(
      dir, "compile " + lens_path("anamorphic.json") + " --fit --degree 5 --train-rays 200 --seed 1 --json -o .");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const double train = j.at("train_rms_um").get<double>(), test = j.at("accuracy").at("rms_position_error_um");
  CAPTURE(train, test);
  CHECK(train * 1.4 < test);
}

TEST_CASE("fit cli: bad fit options and an unreachable --target-um", "[fit][cli]") {
  Scratch dir;
  fs::create_directories(dir / "out");
  {
    const Run r = run_polyopt(dir, "compile " + lens_path("singlet.json") + " --fit --train-rays 0 -o out");
    CHECK(r.status == 2);
    CHECK(r.err.rfind("polyopt: error: --train-rays: ", 0) == 0);
    CHECK(r.out.empty());
  }
  {
    const Run r = run_polyopt(dir, "compile " + lens_path("singlet.json") + " --fit --max-terms -1 -o out");
    CHECK(r.status == 2);
    CHECK(r.err.rfind("polyopt: error: --max-terms: ", 0) == 0);
  }
  {
    // The pupil plane: a distance, and only where the fit has a pupil variable.
    const Run far = run_polyopt(dir, "compile " + lens_path("singlet.json") + " --fit --fit-pupil-mm 1e9 -o out");
    CHECK(far.status == 1);
    CHECK(far.err == "polyopt: error: --fit-pupil-mm: must be a distance within +-10000 mm, got 1000000000\n");
    const Run reverse =
        run_polyopt(dir, "compile " + lens_path("singlet.json") + " --fit --reverse --fit-pupil-mm 3 -o out");
    CHECK(reverse.status == 1);
    CHECK(reverse.err.rfind("polyopt: error: --fit-pupil-mm: applies to a forward fit", 0) == 0);
    CHECK(fs::is_empty(dir / "out"));
  }
  {
    const Run r = run_polyopt(dir, "compile " + lens_path("singlet.json") + " --target-um 0 -o out");
    CHECK(r.status == 2);
    CHECK(r.err.rfind("polyopt: error: --target-um: ", 0) == 0);
  }
  {
    // Far below what any degree reaches on the triplet (about 1e-5 um at degree 15); this tries
    // every odd degree, Taylor and fit.
    const Run r = run_polyopt(dir, "compile " + lens_path("cooke_triplet.json") + " --target-um 0.0000001 -o out");
    CHECK(r.status == 1);
    CHECK(r.err.rfind("polyopt: error: --target-um: no system reaches 1e-07 um RMS over 0-80 % of the field; the "
                      "best was ",
                      0) == 0);
    CHECK(r.out.empty());
  }
  CHECK(fs::is_empty(dir / "out"));
}

TEST_CASE("fit cli: --target-um picks a system that meets it", "[fit][cli]") {
  Scratch dir;
  const Run r = run_polyopt(dir, "compile " + lens_path("double_gauss_50mm.json") + " --target-um 5 --json -o .");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  CHECK((j.at("method") == "fit" || j.at("method") == "taylor"));
  CHECK(j.at("test_rms_um").at("0-80%").get<double>() <= 5);
  // The cheapest: the system one degree step below misses the target with both methods.
  const int degree = j.at("degree");
  CAPTURE(degree, j.at("method"));
  const Lens lens = lens_file("double_gauss_50mm.json");
  if (degree > 1) {
    for (bool fit : {false, true}) {
      CompiledLens c;
      try {
        c = compile(lens, degree - 2, fit);
      } catch (const Error&) {
        continue;
      }
      CHECK(standard_accuracy(lens, c).inner.rms_position_um > 5);
    }
  }
  if (j.at("method") == "fit") CHECK(standard_accuracy(lens, compile(lens, degree, false)).inner.rms_position_um > 5);
  // The text form names the method too.
  const Run text = run_polyopt(dir, "compile " + lens_path("double_gauss_50mm.json") + " --target-um 5 -o .");
  REQUIRE(text.status == 0);
  CHECK_THAT(text.out, Catch::Contains(std::string(": ") + (j.at("method") == "fit" ? "fit" : "Taylor expansion") +
                                       " of degree " + std::to_string(degree)));
}

TEST_CASE("fit cli: eval of a fitted blob warns of rays outside its domain and keeps their rows", "[fit][cli]") {
  Scratch dir;
  REQUIRE(
      run_polyopt(dir, "compile " + lens_path("double_gauss_50mm.json") + " --fit --degree 5 --train-rays 3000 -o .")
          .status == 0);
  const CompiledLens c = load_blob(dir / "double_gauss_50mm.poly");
  REQUIRE(c.domain.fitted);
  // On the axis (inside), beyond the domain's x, and beyond its dx.
  const double x_out = 1.5 * c.domain.hi[0], dx_out = std::min(0.99, 1.5 * c.domain.hi[2]);
  {
    std::ofstream rays(dir / "rays.csv");
    rays << "x,y,dx,dy\n0,0,0,0\n" << fmt::format("{},0,0,0\n0,0,{},0\n", x_out, dx_out);
  }
  const Run r = run_polyopt(dir, "eval double_gauss_50mm.poly rays.csv -o out.csv");
  REQUIRE(r.status == 0);
  CHECK(r.err ==
        "polyopt: 2 of 3 rays lie outside the domain the polynomials were fitted on (" + c.domain.describe(4) + ")\n");
  const std::string csv = read_text(dir / "out.csv");
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 4);  // header and every ray

  // Rays inside the domain: no warning. A Taylor blob: never.
  {
    std::ofstream rays(dir / "inside.csv");
    rays << "x,y,dx,dy\n0,0,0,0\n" << fmt::format("{},0,{},0\n", 0.5 * c.domain.hi[0], 0.5 * c.domain.hi[2]);
  }
  const Run inside = run_polyopt(dir, "eval double_gauss_50mm.poly inside.csv -o inside_out.csv");
  REQUIRE(inside.status == 0);
  CHECK(inside.err.empty());
  REQUIRE(run_polyopt(dir, "compile " + lens_path("double_gauss_50mm.json") + " --degree 5 -o .").status == 0);
  const Run taylor = run_polyopt(dir, "eval double_gauss_50mm.poly rays.csv -o taylor_out.csv");
  REQUIRE(taylor.status == 0);
  CHECK(taylor.err.empty());
}
#endif

TEST_CASE("fit: the fitted transmittance follows the exact tracer's absorption", "[fit]") {
  Lens lens = lens_file("cooke_triplet.json");
  for (Surface& s : lens.surfaces) {
    const OpticalMaterial& m = s.material;
    if (m.is_air()) continue;
    s.material = OpticalMaterial::catalogue_glass(m.maker(), m.name(), m.formula(), m.coefficients(), m.min_lambda_nm(),
                                                  m.max_lambda_nm(), {{0.45, 3e-6}, {0.55, 1.5e-6}, {0.65, 1e-6}});
  }
  Lens clear = lens;
  clear.absorption = false;
  CompileOptions o;
  o.train_rays = 3000;
  const CompiledLens fit = compile(lens, 5, true, o);
  const RaySet set = standard_rays(lens, ray_set_options_for(fit, 500));
  const ExactReference reference = exact_reference(lens, fit);
  const ExactReference reference_clear = exact_reference(clear, fit);
  double error = 0, absorbed = 0;
  std::size_t n = 0;
  for (const RayIn& r : set.rays) {
    const TraceResult exact = trace_exact(reference.lens, r, reference.options);
    const TraceResult p = evaluate_compiled(fit, r);
    if (!exact.valid() || !p.valid()) continue;
    error = std::max(error, std::abs(p.transmittance - exact.transmittance));
    absorbed = std::max(
        absorbed, trace_exact(reference_clear.lens, r, reference_clear.options).transmittance - exact.transmittance);
    ++n;
  }
  CAPTURE(n, error, absorbed);
  REQUIRE(n > 100);
  CHECK(absorbed > 0.05);
  CHECK(error < absorbed / 10);
}
