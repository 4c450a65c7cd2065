// The rotationally symmetric form: it reproduces the compiled polynomials, and only for lenses
// that have the symmetry.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "compile/compiler.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "compile/ray_set.h"
#include "compile/symmetric_form.h"

using namespace polyopt;

namespace {
Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }

double eval(const SparsePoly& p, const double* v) { return p.evaluate(v); }
}  // namespace

TEST_CASE("the symmetric form gives the same ray map, transmittance and apertures", "[compile]") {
  for (const char* name : {"double_gauss_50mm.json", "achromat.json", "aspheric.json"}) {
    for (bool spectral : {false, true}) {
      const Lens lens = lens_file(name);
      CompileOptions o;
      o.degree = 7;
      o.spectral = spectral;
      const CompiledLens c = compile_lens(lens, o);
      const auto form = find_symmetric_form(c);
      INFO(name << (spectral ? " spectral" : ""));
      REQUIRE(form.has_value());
      CHECK(form->num_invariants == (spectral ? 4 : 3));
      REQUIRE(form->apertures.size() == c.apertures.size());
      std::mt19937 rng(7);
      std::uniform_real_distribution<double> pos(-5, 5), dir(-0.15, 0.15), dl(-100, 100);
      for (int i = 0; i < 200; ++i) {
        const double x[5] = {pos(rng), pos(rng), dir(rng), dir(rng), spectral ? dl(rng) : 0.0};
        const double inv[4] = {x[0] * x[0] + x[1] * x[1], x[2] * x[2] + x[3] * x[3], x[0] * x[2] + x[1] * x[3], x[4]};
        const double pa = eval(form->position.a, inv), pb = eval(form->position.b, inv);
        const double da = eval(form->direction.a, inv), db = eval(form->direction.b, inv);
        CHECK(std::abs(pa * x[0] + pb * x[2] - eval(c.main[0], x)) < 1e-9);
        CHECK(std::abs(pa * x[1] + pb * x[3] - eval(c.main[1], x)) < 1e-9);
        CHECK(std::abs(da * x[0] + db * x[2] - eval(c.main[2], x)) < 1e-12);
        CHECK(std::abs(da * x[1] + db * x[3] - eval(c.main[3], x)) < 1e-12);
        CHECK(std::abs(eval(form->transmittance, inv) - eval(c.modulation, x)) < 1e-12);
        for (std::size_t a = 0; a < c.apertures.size(); ++a) {
          const double A = eval(form->apertures[a].a, inv), B = eval(form->apertures[a].b, inv);
          CHECK(std::abs(A * x[0] + B * x[2] - eval(c.apertures[a].x, x)) < 1e-9);
        }
      }
      // Far fewer terms: the point of the form.
      std::size_t generic = 0, symmetric = 0;
      for (const auto& p : c.main) generic += p.num_terms();
      symmetric = form->position.a.num_terms() + form->position.b.num_terms() + form->direction.a.num_terms() +
                  form->direction.b.num_terms();
      CHECK(3 * symmetric < generic);
    }
  }
}

TEST_CASE("lenses without rotational symmetry have no symmetric form", "[compile]") {
  const Lens lens = lens_file("anamorphic.json");
  CompileOptions o;
  o.degree = 5;
  CHECK_FALSE(find_symmetric_form(compile_lens(lens, o)).has_value());
  // A decentred polynomial (an x' with an even term in x) is refused, not approximated.
  CompiledLens c = compile_lens(lens_file("singlet.json"), o);
  c.main[0].coefficients.push_back(1e-3);
  c.main[0].exponents.insert(c.main[0].exponents.end(), {2, 0, 0, 0});
  CHECK_FALSE(find_symmetric_form(c).has_value());
}

TEST_CASE("the batch evaluator agrees with the reference evaluation in both forms", "[compile]") {
  for (const char* name : {"tessar.json", "anamorphic.json"}) {
    const Lens lens = lens_file(name);
    CompileOptions o;
    o.degree = 7;
    const CompiledLens c = compile_lens(lens, o);
    const BatchEvaluator batch(c);
    std::vector<RayIn> rays;
    for (int i = -15; i <= 15; ++i)
      for (int j = -15; j <= 15; ++j) rays.push_back({i * 0.6, j * 0.5, 0.01 * i, -0.008 * j, lens.wavelength_nm});
    std::vector<TraceResult> out(rays.size());
    batch.evaluate(rays.data(), rays.size(), out.data());
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const TraceResult r = evaluate_compiled(c, rays[i]);
      INFO(name << " ray " << i);
      REQUIRE(out[i].valid() == r.valid());
      if (!r.valid()) continue;
      CHECK(std::abs(out[i].x - r.x) < 1e-9);
      CHECK(std::abs(out[i].y - r.y) < 1e-9);
      CHECK(std::abs(out[i].dx - r.dx) < 1e-12);
      CHECK(std::abs(out[i].transmittance - r.transmittance) < 1e-12);
    }
  }
}

TEST_CASE("expanding the symmetric form gives the compiled polynomials back; pruning keeps the symmetry", "[compile]") {
  const Lens lens = lens_file("cooke_triplet.json");
  CompileOptions o;
  o.degree = 7;
  const CompiledLens c = compile_lens(lens, o);
  const auto form = find_symmetric_form(c);
  REQUIRE(form.has_value());
  CompiledLens back = c;
  expand_symmetric_form(*form, back);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pos(-6, 6), dir(-0.12, 0.12);
  for (int i = 0; i < 100; ++i) {
    const double x[5] = {pos(rng), pos(rng), dir(rng), dir(rng), 0};
    for (int k = 0; k < 4; ++k) CHECK(std::abs(back.main[k].evaluate(x) - c.main[k].evaluate(x)) < 1e-9);
    CHECK(std::abs(back.modulation.evaluate(x) - c.modulation.evaluate(x)) < 1e-12);
  }
  // Pruned at 20 um: fewer terms, still symmetric, still close to the unpruned lens.
  CompileOptions pruned_options = o;
  pruned_options.prune_um = 20;
  const CompiledLens pruned = compile_lens(lens, pruned_options);
  std::size_t before = 0, after = 0;
  for (const auto& a : c.apertures) before += a.x.num_terms();
  for (const auto& a : pruned.apertures) after += a.x.num_terms();
  CHECK(after < before);
  const auto pruned_form = find_symmetric_form(pruned);
  REQUIRE(pruned_form.has_value());
  // Still close, in numbers. Each dropped term of A (or B) in A (x, y) + B (dx, dy) moves a ray
  // of the standard set by less than 20 um, so by the triangle inequality the image moves by
  // less than 20 um times the number of dropped position terms, on those very rays.
  const std::size_t dropped = form->position.a.num_terms() + form->position.b.num_terms() -
                              pruned_form->position.a.num_terms() - pruned_form->position.b.num_terms();
  REQUIRE(dropped > 0);
  const RaySet set = standard_rays(lens, ray_set_options_for(c, 2000));
  double largest = 0, sum2 = 0;
  for (const RayIn& r : set.rays) {
    const double x[5] = {r.x, r.y, r.dx, r.dy, 0};
    const double shift = std::hypot(pruned.main[0].evaluate(x) - c.main[0].evaluate(x),
                                    pruned.main[1].evaluate(x) - c.main[1].evaluate(x));
    largest = std::max(largest, shift);
    sum2 += shift * shift;
  }
  const double rms_um = 1e3 * std::sqrt(sum2 / static_cast<double>(set.rays.size()));
  CAPTURE(dropped, largest * 1e3, rms_um);
  CHECK(largest * 1e3 < 20.0 * static_cast<double>(dropped));
  // And on average well below the threshold itself.
  CHECK(rms_um < 20.0);
}

namespace {
/// The index of the term of `p` with exponents `e`, or p.num_terms() when there is none.
std::size_t term_index(const SparsePoly& p, std::array<int, 4> e) {
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    bool same = true;
    for (int v = 0; v < 4; ++v) same = same && p.term_exponents(t)[v] == e[v];
    if (same) return t;
  }
  return p.num_terms();
}

/// Whether every term of x' and dx' has odd degree in (x, dx) and even degree in (y, dy): the
/// parity a symmetric lens has, and all the shortcut in find_symmetric_form looks at.
bool has_symmetric_parity(const CompiledLens& c) {
  for (const SparsePoly* p : {&c.main[0], &c.main[2]})
    for (std::size_t t = 0; t < p->num_terms(); ++t) {
      const std::uint8_t* e = p->term_exponents(t);
      if ((e[0] + e[2]) % 2 != 1 || (e[1] + e[3]) % 2 != 0) return false;
    }
  return true;
}
}  // namespace

TEST_CASE("a lens with the parity of a symmetric one but not its A/B structure is refused by the least squares",
          "[compile]") {
  CompileOptions o;
  o.degree = 5;
  const CompiledLens c = compile_lens(lens_file("singlet.json"), o);
  REQUIRE(find_symmetric_form(c).has_value());
  // In x' = A(rho, mu, nu) x + B dx only A's rho term makes x^3 and x y^2, as rho x = x^3 + x y^2,
  // so the two coefficients are equal. Change one of them by a part in a thousand (of the
  // parity x' must have: odd in x, even in y), in x', in y' (x^2 y against y^3), in an
  // aperture and, for the scalar transmittance T(rho, mu, nu), its x^4 against its x^2 y^2 (rho^2 = x^4 + 2 x^2 y^2 +
  // y^4).
  const std::array<int, 4> x_y2 = {1, 2, 0, 0}, x3 = {3, 0, 0, 0}, x2_y = {2, 1, 0, 0}, x4 = {4, 0, 0, 0};
  auto perturbed = [&](SparsePoly& p, std::array<int, 4> e) {
    const std::size_t t = term_index(p, e);
    REQUIRE(t < p.num_terms());
    p.coefficients[t] *= 1.001;
  };
  {
    CompiledLens bad = c;
    REQUIRE(term_index(bad.main[0], x3) < bad.main[0].num_terms());
    perturbed(bad.main[0], x_y2);
    CHECK(has_symmetric_parity(bad));
    CHECK_FALSE(find_symmetric_form(bad).has_value());
  }
  {
    CompiledLens bad = c;
    perturbed(bad.main[1], x2_y);
    CHECK(has_symmetric_parity(bad));
    CHECK_FALSE(find_symmetric_form(bad).has_value());
  }
  {
    CompiledLens bad = c;
    REQUIRE_FALSE(bad.apertures.empty());
    perturbed(bad.apertures.back().x, x_y2);
    CHECK(has_symmetric_parity(bad));
    CHECK_FALSE(find_symmetric_form(bad).has_value());
  }
  {
    CompiledLens bad = c;
    perturbed(bad.modulation, x4);
    CHECK(has_symmetric_parity(bad));
    CHECK_FALSE(find_symmetric_form(bad).has_value());
  }
  // A change at round-off (a part in 1e15) is not a broken symmetry.
  CompiledLens close = c;
  close.main[0].coefficients[term_index(close.main[0], x_y2)] *= 1 + 1e-15;
  CHECK(find_symmetric_form(close).has_value());
}
