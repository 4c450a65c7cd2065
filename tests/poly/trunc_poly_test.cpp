// Tests of truncated polynomials (src/poly/trunc_poly.h): ring identities, truncation semantics,
// powers, derivatives, evaluation, export and the supplement's type names.
#include <catch2/catch.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "poly/composition.h"
#include "poly/poly_term.h"
#include "poly/trunc_poly.h"
#include "poly/trunc_poly_system.h"
#include "poly_test_util.h"

using namespace polyopt;
using namespace polyopt::test;

TEMPLATE_TEST_CASE("TruncPoly multiplication is commutative, associative and distributes over +", "[poly][trunc_poly]",
                   Var<2>, Var<3>, Var<4>, Var<5>, Var<6>) {
  constexpr int N = TestType::value;
  using P = TruncPoly<double, N>;
  std::mt19937 rng(1234 + N);
  for (int degree : kRingDegrees) {
    const P a = random_poly<double, N>(degree, rng), b = random_poly<double, N>(degree, rng),
            c = random_poly<double, N>(degree, rng);
    CAPTURE(N, degree);
    const P ab = a * b, ba = b * a;
    REQUIRE(ab.degree() == degree);
    CHECK(rel_diff(ab, ba) < 1e-13);
    const P left = (a * b) * c, right = a * (b * c);
    CHECK(rel_diff(left, right) < 1e-12);
    const P dist_l = a * (b + c), dist_r = a * b + a * c;
    CHECK(rel_diff(dist_l, dist_r) < 1e-12);
    const P dist_m = (a - b) * c, dist_n = a * c - b * c;
    CHECK(rel_diff(dist_m, dist_n) < 1e-12);
    // Units: 1 and 0 (with and without a degree of their own).
    CHECK(max_diff(a * P(1.0), a) == 0.0);
    CHECK(max_diff(a * P::constant(1.0, degree), a) == 0.0);
    CHECK(max_abs(a * P::zero(degree)) == 0.0);
    CHECK(max_diff(a + P(), a) == 0.0);
    CHECK(max_abs(a - a) == 0.0);
    // Scalars act coefficient by coefficient.
    const P scaled = 2.5 * a;
    double scale_error = 0;
    for (std::size_t i = 0; i < a.size(); ++i) scale_error = std::max(scale_error, std::abs(scaled[i] - 2.5 * a[i]));
    CHECK(scale_error == 0.0);
  }
}

TEST_CASE("a product's coefficients are the sums over pairs of monomials", "[poly][trunc_poly]") {
  // Independent of the product table: multiply term by term through exponents.
  std::mt19937 rng(77);
  const int degree = 6;
  const auto a = random_poly<double, 3>(degree, rng), b = random_poly<double, 3>(degree, rng);
  const auto ab = a * b;
  auto expected = Poly3d::zero(degree);
  for (const auto& ta : a.terms())
    for (const auto& tb : b.terms()) expected.add(ta * tb);
  CHECK(rel_diff(ab, expected) < 1e-13);
}

TEST_CASE("truncation: nothing above the working degree survives, mixed degrees take the lower", "[poly][trunc_poly]") {
  using P = Poly4d;
  std::mt19937 rng(99);
  const P a = random_poly<double, 4>(5, rng), b = random_poly<double, 4>(3, rng);
  const std::size_t n3 = MonomialIndex::count(4, 3);

  SECTION("+, - and * take the lower degree, in either order") {
    for (const P& r : {a + b, b + a, a - b, b - a, a * b, b * a}) {
      CHECK(r.degree() == 3);
      CHECK(r.size() == n3);
      CHECK(r.max_term_degree() <= 3);
    }
    P c = a;
    c += b;
    CHECK(c.degree() == 3);
    c = a;
    c *= b;
    CHECK(c.degree() == 3);
  }
  SECTION("truncation commutes with the operations") {
    // The exact product of degree-5 and degree-3 polynomials has degree 8.
    const P exact = a.with_degree(8) * b.with_degree(8);
    CHECK(exact.max_term_degree() == 8);
    CHECK(rel_diff(exact.truncated(3), a * b) < 1e-14);
    CHECK(rel_diff((a.with_degree(8) + b.with_degree(8)).truncated(3), a + b) < 1e-15);
    CHECK(rel_diff(exact.truncated(5), a * b.with_degree(5)) < 1e-14);
  }
  SECTION("the sum keeps the coefficients below the working degree") {
    const P s = a + b;
    for (std::size_t i = 0; i < n3; ++i) REQUIRE(s[i] == a[i] + b[i]);
  }
  SECTION("scalars have no degree and take their partner's") {
    const P two(2.0);
    CHECK(two.degree() == -1);
    CHECK((two + a).degree() == 5);
    CHECK((a * two).degree() == 5);
    CHECK((b - 2.0).degree() == 3);
    CHECK((2.0 - b).degree() == 3);
    CHECK((two * two).degree() == -1);
    CHECK((two * two).constant_term() == 4.0);
  }
  SECTION("pow stays at the base's degree") {
    const P p3 = pow(a, 3);
    CHECK(p3.degree() == 5);
    CHECK(p3.max_term_degree() <= 5);
    CHECK(rel_diff(p3, a * a * a) < 1e-13);
    CHECK(max_diff(pow(a, 1), a) == 0.0);
    const P p0 = pow(a, 0);
    CHECK(p0.degree() == 5);
    CHECK(p0.constant_term() == 1.0);
    CHECK(p0.num_terms() == 1);
    // Powers of a polynomial without a constant term start at degree k.
    const P q = random_poly<double, 4>(5, rng, false);
    CHECK(pow(q, 6).num_terms() == 0);
    CHECK(pow(q, 5).max_term_degree() == 5);
  }
  SECTION("composition takes the lowest degree of outer and inner") {
    auto inner = random_system<double, 4, 4>(5, rng, false);
    const P outer3 = b;
    const P composed = inner >> outer3;
    CHECK(composed.degree() == 3);
    CHECK(composed.max_term_degree() <= 3);
    auto inner3 = inner.truncated(2);
    const P composed2 = inner3 >> a;
    CHECK(composed2.degree() == 2);
    CHECK(composed2.size() == MonomialIndex::count(4, 2));
    // The low-degree part only depends on the low-degree parts of the operands.
    CHECK(rel_diff(composed2, inner.truncated(2) >> a.truncated(2)) < 1e-14);
  }
  SECTION("the derivative loses one degree") {
    const P d = a.derivative(1);
    CHECK(d.degree() == 4);
    CHECK(d.size() == MonomialIndex::count(4, 4));
    CHECK(P::constant(3.0, 0).derivative(0).degree() == 0);
    CHECK(P::constant(3.0, 0).derivative(0).constant_term() == 0.0);
  }
  SECTION("truncated() never raises the degree, with_degree() does") {
    CHECK(b.truncated(5).degree() == 3);
    CHECK(b.with_degree(5).degree() == 5);
    CHECK(b.with_degree(5).max_term_degree() <= 3);
    CHECK(a.truncated(2).degree() == 2);
    CHECK(a.truncated(2).max_term_degree() <= 2);
  }
  SECTION("a term above the degree is dropped") {
    P p = P::zero(2);
    p.add(PolyTerm<double, 4>(1.0, {3, 0, 0, 0}));
    CHECK(p.num_terms() == 0);
    CHECK(P(PolyTerm<double, 4>(1.0, {1, 1, 1, 0}), 2).num_terms() == 0);
    CHECK(p.coefficient({3, 0, 0, 0}) == 0.0);
  }
}

TEST_CASE("(x0 + x1 + 1)^5 has the multinomial coefficients", "[poly][trunc_poly]") {
  const auto p = Poly2d::variable(0, 5) + Poly2d::variable(1, 5) + 1.0;
  for (const Poly2d& q : {pow(p, 5), p * p * p * p * p}) {
    CHECK(q.degree() == 5);
    CHECK(q.num_terms() == MonomialIndex::count(2, 5));
    for (int a = 0; a <= 5; ++a)
      for (int b = 0; a + b <= 5; ++b) {
        CAPTURE(a, b);
        const double expected = factorial(5) / (factorial(a) * factorial(b) * factorial(5 - a - b));
        CHECK(q.coefficient({a, b}) == expected);
      }
  }
  // Truncated to degree 3 (afterwards or throughout), exactly the terms of degree <= 3 remain.
  const auto p3 = Poly2d::variable(0, 3) + Poly2d::variable(1, 3) + 1.0;
  for (const Poly2d& q : {pow(p, 5).truncated(3), pow(p3, 5)}) {
    CHECK(q.degree() == 3);
    const auto terms = q.terms();
    CHECK(terms.size() == MonomialIndex::count(2, 3));
    for (const auto& t : terms) {
      CAPTURE(t.exponents[0], t.exponents[1]);
      CHECK(t.degree() <= 3);
      const int a = t.exponents[0], b = t.exponents[1];
      CHECK(t.coefficient == factorial(5) / (factorial(a) * factorial(b) * factorial(5 - a - b)));
    }
  }
}

TEST_CASE("derivative and jacobian agree with central finite differences", "[poly][trunc_poly]") {
  std::mt19937 rng(2024);
  const auto s = random_system<double, 4, 4>(6, rng);
  const double x[4] = {0.31, -0.42, 0.17, 0.55};
  const double h = 1e-5;
  const auto J = s.jacobian(x);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      double xp[4], xm[4];
      std::copy(x, x + 4, xp);
      std::copy(x, x + 4, xm);
      xp[j] += h;
      xm[j] -= h;
      const double fd = (s[i].evaluate(xp) - s[i].evaluate(xm)) / (2 * h);
      const double d = s[i].derivative(j).evaluate(x);
      CAPTURE(i, j, fd, d, J[i][j]);
      CHECK(std::abs(d - fd) < 1e-7 * std::max(1.0, std::abs(fd)));
      CHECK(J[i][j] == d);
    }
  // Exactly: d/dx0 (2 x0^3 x1 + x1^2) = 6 x0^2 x1.
  const auto x0 = Poly2d::variable(0, 4), x1 = Poly2d::variable(1, 4);
  const auto q = 2.0 * x0 * x0 * x0 * x1 + x1 * x1;
  const auto dq = q.derivative(0);
  CHECK(dq.num_terms() == 1);
  CHECK(dq.coefficient({2, 1}) == 6.0);
  const auto dq1 = q.derivative(1);
  CHECK(dq1.num_terms() == 2);
  CHECK(dq1.coefficient({3, 0}) == 2.0);
  CHECK(dq1.coefficient({0, 1}) == 2.0);
}

TEST_CASE("evaluate in float, evaluate_double and a direct sum over the terms agree", "[poly][trunc_poly]") {
  std::mt19937 rng(8);
  for (int degree : {0, 1, 3, 5, 9}) {
    CAPTURE(degree);
    const auto p = random_poly<float, 4>(degree, rng);
    const float xf[4] = {0.5f, -0.25f, 0.75f, 0.125f};
    long double direct = 0, magnitude = 0;
    for (const auto& t : p.terms()) {
      long double v = t.coefficient;
      for (int k = 0; k < 4; ++k)
        for (int e = 0; e < t.exponents[k]; ++e) v *= xf[k];
      direct += v;
      magnitude += std::abs(v);
    }
    const float ef = p.evaluate(xf);
    const double ed = p.evaluate_double(xf);
    CAPTURE(static_cast<double>(direct), ed, ef);
    CHECK(std::abs(ed - static_cast<double>(direct)) <= 1e-14 * static_cast<double>(magnitude) + 1e-300);
    CHECK(std::abs(static_cast<double>(ef) - static_cast<double>(direct)) <=
          1e-6 * static_cast<double>(magnitude) + 1e-30);
    // A term evaluates to its own value.
    for (const auto& t : p.terms()) {
      long double v = t.coefficient;
      for (int k = 0; k < 4; ++k)
        for (int e = 0; e < t.exponents[k]; ++e) v *= xf[k];
      REQUIRE(std::abs(static_cast<double>(t.evaluate(xf)) - static_cast<double>(v)) <=
              1e-6 * std::abs(static_cast<double>(v)));
    }
  }
  // A system evaluates each equation; evaluate_double matches the double polynomials.
  const auto s = random_system<double, 4, 4>(5, rng);
  const double x[4] = {0.1, 0.2, -0.3, 0.4};
  double out[4], outd[4];
  float outf[4];
  s.evaluate(x, out);
  s.evaluate_double(x, outd);
  const auto sf = s.cast<float>();
  const float xf[4] = {0.1f, 0.2f, -0.3f, 0.4f};
  sf.evaluate(xf, outf);
  for (int k = 0; k < 4; ++k) {
    CAPTURE(k, out[k], outd[k], outf[k]);
    CHECK(std::abs(out[k] - s[k].evaluate(x)) < 1e-14);
    CHECK(outd[k] == out[k]);
    CHECK(std::abs(static_cast<double>(outf[k]) - out[k]) < 1e-5);
  }
  // Mixed degrees within one system.
  TruncPolySystem<double, 2, 2> m;
  m[0] = Poly2d::variable(0, 1);
  m[1] = pow(Poly2d::variable(1, 6) + 1.0, 6);
  const double y[2] = {0.5, 0.5};
  double my[2];
  m.evaluate(y, my);
  CHECK(my[0] == 0.5);
  CHECK(my[1] == Approx(std::pow(1.5, 6)).epsilon(1e-14));
}

TEST_CASE("export_terms gives flat arrays in graded order", "[poly][export]") {
  std::mt19937 rng(3);
  auto p = random_poly<double, 4>(5, rng);
  // Zero out every third coefficient so that only the non-zero terms are exported.
  for (std::size_t i = 0; i < p.size(); i += 3) p[i] = 0;
  std::vector<float> coefficients;
  std::vector<int> exponents;
  export_terms(p, coefficients, exponents);
  REQUIRE(coefficients.size() == p.num_terms());
  REQUIRE(exponents.size() == 4 * p.num_terms());
  const auto terms = p.terms();
  REQUIRE(terms.size() == coefficients.size());
  int last_degree = 0;
  for (std::size_t k = 0; k < terms.size(); ++k) {
    CAPTURE(k);
    CHECK(coefficients[k] == static_cast<float>(terms[k].coefficient));
    int d = 0;
    for (int v = 0; v < 4; ++v) {
      CHECK(exponents[4 * k + v] == terms[k].exponents[v]);
      d += exponents[4 * k + v];
    }
    CHECK(d >= last_degree);
    last_degree = d;
    CHECK(p.coefficient(terms[k].exponents) == terms[k].coefficient);
  }
  // Appends, with any element types.
  std::vector<double> c2{42.0};
  std::vector<std::uint8_t> e2;
  export_terms(Poly2d::variable(1, 2) * 3.0, c2, e2);
  CHECK(c2 == std::vector<double>{42.0, 3.0});
  CHECK(e2 == std::vector<std::uint8_t>{0, 1});
}

TEST_CASE("the supplement's predefined type names exist", "[poly][types]") {
  STATIC_REQUIRE(std::is_same<Term2f, PolyTerm<float, 2>>::value);
  STATIC_REQUIRE(std::is_same<Term4d, PolyTerm<double, 4>>::value);
  STATIC_REQUIRE(std::is_same<Poly3d, TruncPoly<double, 3>>::value);
  STATIC_REQUIRE(std::is_same<Poly4f, TruncPoly<float, 4>>::value);
  STATIC_REQUIRE(std::is_same<Poly6d, TruncPoly<double, 6>>::value);
  STATIC_REQUIRE(std::is_same<System42f, TruncPolySystem<float, 4, 2>>::value);
  STATIC_REQUIRE(std::is_same<System44f, TruncPolySystem<float, 4, 4>>::value);
  STATIC_REQUIRE(std::is_same<System44d, TruncPolySystem<double, 4, 4>>::value);
  STATIC_REQUIRE(std::is_same<System54d, TruncPolySystem<double, 5, 4>>::value);
  STATIC_REQUIRE(std::is_same<System55d, TruncPolySystem<double, 5, 5>>::value);
  STATIC_REQUIRE(std::is_same<System41f, TruncPolySystem<float, 4, 1>>::value);
  STATIC_REQUIRE(System42f::num_in == 4);
  STATIC_REQUIRE(System42f::num_out == 2);
  STATIC_REQUIRE(Poly3d::num_vars == 3);
}

TEST_CASE("the derivative of a constant without a degree is the constant 0", "[poly][trunc_poly][bug]") {
  // Until fixed this crashes the test binary (out-of-bounds write), so it comes last in the file.
  // TruncPoly(3.0) has no degree of its own (degree() == -1); its derivative is 0, also without one.
  const Poly4d three(3.0);
  const Poly4d d = three.derivative(2);
  CHECK(d.degree() == -1);
  CHECK(d.constant_term() == 0.0);
  CHECK(d.size() == 1);
}
