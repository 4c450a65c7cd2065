// The evaluation plan's operation count (count_operations): on a system small enough to count
// by hand, and against the operators in the code the emitter writes from the same plan.
#include "compile/eval_plan.h"

#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "compile/sampling.h"
#include "emit/emitter.h"
#include "emit/spelling.h"

namespace polyopt {
namespace {

/// A 4-variable polynomial of the given (coefficient, exponents) terms.
SparsePoly poly(const std::vector<std::pair<double, std::vector<int>>>& terms) {
  SparsePoly p;
  p.num_vars = 4;
  for (const auto& [c, e] : terms) {
    p.coefficients.push_back(c);
    for (int v : e) p.exponents.push_back(static_cast<std::uint8_t>(v));
  }
  return p;
}

/// x' = x + 2 x^2 y, y' = 3, dx' = 0, dy' = y, transmittance 1, no aperture: general form.
CompiledLens tiny_system() {
  CompiledLens c;
  c.name = "tiny";
  c.degree = 3;
  c.main[0] = poly({{1, {1, 0, 0, 0}}, {2, {2, 1, 0, 0}}});
  c.main[1] = poly({{3, {0, 0, 0, 0}}});
  c.main[2] = poly({});
  c.main[3] = poly({{1, {0, 1, 0, 0}}});
  c.modulation = poly({{1, {0, 0, 0, 0}}});
  return c;
}

TEST_CASE("eval plan: the operations of a tiny system, counted by hand", "[eval_plan]") {
  const EvalPlan plan = make_eval_plan(tiny_system());
  // x^2 y needs x^2 first: two products.
  REQUIRE(plan.num_products() == 2);

  SECTION("as the emitter writes it") {
    // Input: 4 finiteness subtractions, dx dx (multiply) + dy dy (multiply-add).
    // Products: 2 multiplies. x': 1 x (multiply) + 2 x^2 y (multiply-add); y': the constant, no
    // operation; dx': none; dy': 1 y (multiply); transmittance: the constant.
    // Outputs: 5 finiteness subtractions, dx' dx' + dy' dy' (a multiply and a multiply-add).
    const PlanOperations ops = count_operations(plan, kEmittedArithmetic);
    CHECK(ops.fma == 3);
    CHECK(ops.other == 5 + 2 + 1 + 1 + 6);
    CHECK(ops.sqrt_div == 0);
    CHECK(ops.flops() == 2 * 3 + 15);
  }
  SECTION("as the CPU evaluator does it") {
    // Every term a multiply-add into eight partial sums from zero, which are then added (7
    // additions per non-empty sum: x', y', dy', transmittance); no finiteness subtractions.
    const PlanOperations ops = count_operations(plan, kEvaluatorArithmetic);
    CHECK(ops.fma == 1 + 2 + 1 + 1 + 1 + 1);
    CHECK(ops.other == 1 + 2 + 4 * 7 + 1);
    CHECK(ops.sqrt_div == 0);
  }
}

TEST_CASE("eval plan: a long sum is counted in the emitter's four chains", "[eval_plan]") {
  // x' = 1 + x + y + ... : ten terms, the constant first, over nine distinct monomials of
  // degree <= 2, so that the sum is split into four chains (terms 0, 4, 8 | 1, 5, 9 | ...).
  CompiledLens c = tiny_system();
  c.main[0] = poly({{1, {0, 0, 0, 0}},
                    {1, {1, 0, 0, 0}},
                    {1, {0, 1, 0, 0}},
                    {1, {0, 0, 1, 0}},
                    {1, {0, 0, 0, 1}},
                    {1, {2, 0, 0, 0}},
                    {1, {1, 1, 0, 0}},
                    {1, {0, 2, 0, 0}},
                    {1, {0, 0, 2, 0}},
                    {1, {0, 0, 1, 1}}});
  const EvalPlan plan = make_eval_plan(c);
  const PlanOperations all = count_operations(plan, kEmittedArithmetic);
  c.main[0] = poly({});
  const EvalPlan without_plan = make_eval_plan(c);
  const PlanOperations without = count_operations(without_plan, kEmittedArithmetic);
  // The five products of degree 2, none without x'.
  REQUIRE(plan.num_products() == 5);
  REQUIRE(without_plan.num_products() == 0);
  // The four chains start with terms 0 (the constant: nothing), 1, 2, 3 (multiplies); the six
  // later terms are multiply-adds; three additions join the chains; five product multiplies.
  CHECK(all.fma - without.fma == 6);
  CHECK(all.other - without.other == 3 + 3 + 5);
}

/// The trace function of emitted code, without comments.
std::string trace_function(const std::string& source, const std::string& prefix) {
  const std::size_t start = source.find("\nstatic inline int " + prefix + "_trace(");
  const std::size_t end = source.find("\n}\n", start);
  std::string body;
  std::size_t at = start;
  while (at < end) {
    std::size_t eol = std::min(source.find('\n', at), end);
    std::string line = source.substr(at, eol - at);
    const std::size_t comment = line.find("//");
    if (comment != std::string::npos) line.erase(comment);
    body += line + "\n";
    at = eol + 1;
  }
  return body;
}

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST_CASE("eval plan: the count matches the operators of the emitted code", "[eval_plan]") {
  // Every binary multiply, add and subtract of the generated code is spelled with spaces around
  // it (" * ", " + ", " - "; a leading minus is not), so counting them counts the code's flops:
  // a multiply-add is one multiply and one addition.
  // A call to asin counts with the square roots and divisions. The fits have their variables
  // changed first (the pupil and angle variables, the second also stretched toward the rim).
  const Lens lens = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/double_gauss_50mm.json");
  for (bool symmetric : {true, false}) {
    for (int degree : {3, 5, -3, -5}) {
      CompileOptions o;
      o.degree = std::abs(degree);
      o.fit = degree < 0;
      o.fit_rim_stretch = degree == -5 ? 0.4 : 0;
      o.train_rays = 3000;
      const CompiledLens c = compile_lens(lens, o);
      REQUIRE(c.input.pupil_angle == o.fit);
      REQUIRE(c.input.stretched() == (degree == -5));
      EmitOptions eo;
      eo.prefix = "lens";
      eo.use_symmetry = symmetric;
      const std::string body = trace_function(emit_opencl(c, eo), "lens");
      const PlanOperations ops = count_operations(make_eval_plan(c, symmetric), kEmittedArithmetic);
      INFO("symmetric " << symmetric << ", degree " << o.degree << (o.fit ? ", fit" : "")
                        << (c.input.stretched() ? ", stretched" : ""));
      const std::size_t multiplies = occurrences(body, " * "),
                        additions = occurrences(body, " + ") + occurrences(body, " - ");
      CHECK(2 * ops.fma + ops.other == static_cast<double>(multiplies + additions));
      CHECK(ops.sqrt_div ==
            static_cast<double>(occurrences(body, " / ") + occurrences(body, "sqrt(") + occurrences(body, "asin(")));
      CHECK(ops.fma > 0);
    }
  }
}

TEST_CASE("eval plan: make_sum_plan shares one monomial per exponent across values and derivatives", "[eval_plan]") {
  CompileOptions o;
  o.degree = 7;
  const CompiledLens c = compile_lens(load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/double_gauss_50mm.json"), o);
  REQUIRE(c.symmetric.has_value());
  std::size_t stop = 0;
  for (std::size_t a = 0; a < c.apertures.size(); ++a)
    if (c.apertures[a].stop) stop = a;
  for (bool symmetric : {true, false}) {
    INFO("symmetric form " << symmetric);
    // The aperture sampler's Newton system: two positions' polynomials and their derivatives.
    std::vector<SparsePoly> polys;
    if (symmetric) {
      polys = {c.symmetric->position.a, c.symmetric->position.b, c.symmetric->apertures[stop].a,
               c.symmetric->apertures[stop].b};
    } else {
      polys = {c.main[0], c.main[1], c.apertures[stop].x, c.apertures[stop].y};
    }
    const int slot_vars = polys[0].num_vars;
    const std::size_t n_values = polys.size();
    for (std::size_t k = 0; k < n_values; ++k)
      for (int v = 0; v < (symmetric ? 3 : 4); ++v) polys.push_back(derivative(polys[k], v));
    std::vector<const SparsePoly*> pointers;
    for (const SparsePoly& p : polys) pointers.push_back(&p);
    const SumPlan s = make_sum_plan(pointers, slot_vars, symmetric);
    REQUIRE(s.sums.size() == polys.size());
    // Each exponent once; each product a lower slot times one variable.
    std::set<std::array<std::uint8_t, 5>> seen;
    for (std::size_t i = 0; i < s.plan.monomials.size(); ++i) {
      const PlanMonomial& m = s.plan.monomials[i];
      CHECK(seen.insert(m.exponents).second);
      if (i < s.plan.first_product()) continue;
      CHECK(m.parent < i);
      std::array<std::uint8_t, 5> e = s.plan.monomials[m.parent].exponents;
      ++e[m.var];
      CHECK(e == m.exponents);
    }
    // The sums reproduce the polynomials at a point (the monomials made as the plan says).
    const double at[5] = {0.3, -0.2, 0.11, 0.07, 0.0};
    std::vector<double> value(s.plan.monomials.size(), 1.0);
    for (int v = 0; v < slot_vars; ++v) value[1 + v] = at[v];
    for (std::size_t i = s.plan.first_product(); i < value.size(); ++i)
      value[i] = value[s.plan.monomials[i].parent] * at[s.plan.monomials[i].var];
    for (std::size_t k = 0; k < polys.size(); ++k) {
      double sum = 0;
      for (std::size_t t = 0; t < s.sums[k].slot.size(); ++t)
        sum += s.sums[k].coefficient[t] * value[s.sums[k].slot[t]];
      const double expected = polys[k].evaluate(at);
      CHECK(std::abs(sum - expected) <= 1e-12 * (1 + std::abs(expected)));
    }
    // Counted: one multiply per product, every term after a chain's first a multiply-add.
    const PlanOperations ops = count_operations(s, kEmittedArithmetic);
    CHECK(ops.other >= static_cast<double>(s.plan.num_products()));
  }
}

}  // namespace
}  // namespace polyopt
