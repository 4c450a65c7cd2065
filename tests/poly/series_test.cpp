// Tests of the power-series functions of truncated polynomials (src/poly/series.h): square
// roots, reciprocals, real powers and compose_series, against identities and known series.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include "base/error.h"
#include "poly/series.h"
#include "poly/trunc_poly.h"

using namespace polyopt;

namespace {

template <int N>
using Var = std::integral_constant<int, N>;

/// A dense polynomial with constant term `p0` and the other coefficients uniform in
/// [-spread, spread].
template <int N>
TruncPoly<double, N> random_poly(int degree, double p0, double spread, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-spread, spread);
  auto p = TruncPoly<double, N>::zero(degree);
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = u(rng);
  p[0] = p0;
  return p;
}

template <int N>
double max_abs(const TruncPoly<double, N>& p) {
  double m = 0;
  for (std::size_t i = 0; i < p.size(); ++i) m = std::max(m, std::abs(p[i]));
  return m;
}

/// Largest coefficient difference relative to the coefficients' size (inf if the degrees differ).
template <int N>
double rel_diff(const TruncPoly<double, N>& a, const TruncPoly<double, N>& b) {
  if (a.degree() != b.degree()) return INFINITY;
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m / std::max({1.0, max_abs(a), max_abs(b)});
}

/// The generalised binomial coefficient C(a, k) = a (a - 1) ... (a - k + 1) / k!.
double binomial(double a, int k) {
  double c = 1;
  for (int i = 0; i < k; ++i) c *= (a - i) / (i + 1);
  return c;
}

double factorial(int n) {
  double r = 1;
  for (int i = 2; i <= n; ++i) r *= i;
  return r;
}

const std::vector<int> kDegrees = {0, 1, 3, 5, 9};

}  // namespace

TEMPLATE_TEST_CASE("sqrt(p)^2 == p and p * (1/p) == 1 up to the working degree", "[poly][series]", Var<1>, Var<2>,
                   Var<4>, Var<6>) {
  constexpr int N = TestType::value;
  using P = TruncPoly<double, N>;
  std::mt19937 rng(100 + N);
  for (int degree : kDegrees) {
    for (double p0 : {0.3, 1.0, 2.5}) {
      CAPTURE(N, degree, p0);
      const P p = random_poly<N>(degree, p0, 0.5, rng);
      const P r = sqrt(p);
      REQUIRE(r.degree() == degree);
      CHECK(r.constant_term() == Approx(std::sqrt(p0)).epsilon(1e-15));
      // Round-off grows with the size of the series' coefficients (large when p0 is small).
      const double sqrt_scale = max_abs(r) * max_abs(r);
      CAPTURE(sqrt_scale);
      CHECK(rel_diff(r * r, p) < 1e-14 * sqrt_scale + 1e-14);
      const P inv = reciprocal(p);
      REQUIRE(inv.degree() == degree);
      const double inv_scale = max_abs(p) * max_abs(inv);
      CAPTURE(inv_scale);
      CHECK(rel_diff(p * inv, P::constant(1.0, degree)) < 1e-14 * inv_scale + 1e-14);
      CHECK(rel_diff(1.0 / p, inv) == 0.0);
      // Negative constants are fine for the reciprocal.
      const P neg = -p;
      CHECK(rel_diff(neg * reciprocal(neg), P::constant(1.0, degree)) < 1e-14 * inv_scale + 1e-14);
    }
  }
}

TEST_CASE("sqrt(1 + x) has the binomial series coefficients", "[poly][series]") {
  for (int degree : {1, 5, 15}) {
    CAPTURE(degree);
    const auto x = Poly1d::variable(0, degree);
    const auto r = sqrt(1.0 + x);
    for (int k = 0; k <= degree; ++k) {
      CAPTURE(k);
      CHECK(r.coefficient({k}) == Approx(binomial(0.5, k)).epsilon(1e-14));
    }
    // (1 + x)^-1/2 and (1 + x)^1/3 too.
    const auto s = pow(1.0 + x, -0.5), t = pow(1.0 + x, 1.0 / 3.0);
    for (int k = 0; k <= degree; ++k) {
      CAPTURE(k);
      CHECK(s.coefficient({k}) == Approx(binomial(-0.5, k)).epsilon(1e-14));
      CHECK(t.coefficient({k}) == Approx(binomial(1.0 / 3.0, k)).epsilon(1e-14));
    }
  }
  // About another point: sqrt(4 + x) = 2 sqrt(1 + x / 4).
  const auto x = Poly1d::variable(0, 6);
  const auto r = sqrt(4.0 + x);
  for (int k = 0; k <= 6; ++k) {
    CAPTURE(k);
    CHECK(r.coefficient({k}) == Approx(2.0 * binomial(0.5, k) * std::pow(0.25, k)).epsilon(1e-14));
  }
  // sqrt(1 + x0 + x1) in two variables: the coefficient of x0^a x1^b is C(1/2, a + b) (a + b)! / (a! b!).
  const auto y = sqrt(1.0 + Poly2d::variable(0, 7) + Poly2d::variable(1, 7));
  for (int a = 0; a <= 7; ++a)
    for (int b = 0; a + b <= 7; ++b) {
      CAPTURE(a, b);
      const double expected = binomial(0.5, a + b) * factorial(a + b) / (factorial(a) * factorial(b));
      CHECK(y.coefficient({a, b}) == Approx(expected).epsilon(1e-13));
    }
}

TEST_CASE("compose_series with exp's Taylor coefficients gives exp", "[poly][series]") {
  const int degree = 9;
  std::vector<double> exp_series(degree + 1);
  for (int k = 0; k <= degree; ++k) exp_series[k] = 1.0 / factorial(k);
  // exp(x0 + x1) = exp(x0) exp(x1): the coefficient of x0^a x1^b is 1 / (a! b!).
  const auto e = compose_series(Poly2d::variable(0, degree) + Poly2d::variable(1, degree), exp_series);
  REQUIRE(e.degree() == degree);
  for (int a = 0; a <= degree; ++a)
    for (int b = 0; a + b <= degree; ++b) {
      CAPTURE(a, b);
      CHECK(e.coefficient({a, b}) == Approx(1.0 / (factorial(a) * factorial(b))).epsilon(1e-14));
    }
  // The series is in p - p0: exp about 2 of (2 + x) scaled by e^2 is exp(2 + x).
  std::vector<double> about2 = exp_series;
  for (auto& c : about2) c *= std::exp(2.0);
  const auto e2 = compose_series(2.0 + Poly1d::variable(0, degree), about2);
  for (int k = 0; k <= degree; ++k) {
    CAPTURE(k);
    CHECK(e2.coefficient({k}) == Approx(std::exp(2.0) / factorial(k)).epsilon(1e-14));
  }
  // Evaluated, the truncated exp approaches the real one like x^(degree + 1).
  const double x[2] = {0.01, 0.02};
  CHECK(std::abs(e.evaluate(x) - std::exp(0.03)) < 1e-18 + std::pow(0.03, degree + 1));
  // A shorter series than the degree stops early; an empty one gives 0.
  const auto lin = compose_series(Poly1d::variable(0, 5), {1.0, 1.0});
  CHECK(lin.num_terms() == 2);
  CHECK(compose_series(Poly1d::variable(0, 5), {}).num_terms() == 0);
}

TEMPLATE_TEST_CASE("division: a / b * b == a", "[poly][series]", Var<2>, Var<3>, Var<5>) {
  constexpr int N = TestType::value;
  std::mt19937 rng(7 * N);
  for (int degree : kDegrees) {
    CAPTURE(N, degree);
    const auto a = random_poly<N>(degree, 0.7, 1.0, rng);
    const auto b = random_poly<N>(degree, -1.3, 0.5, rng);
    const auto q = a / b;
    CHECK(rel_diff(q * b, a) < 1e-11);
    CHECK(rel_diff(q, a * reciprocal(b)) == 0.0);
    // By scalars.
    CHECK(rel_diff(a / 4.0, a * 0.25) == 0.0);
    CHECK(rel_diff(2.0 / b * b, TruncPoly<double, N>::constant(2.0, degree)) < 1e-11);
    CHECK(rel_diff(2 / b, 2.0 / b) == 0.0);
  }
}

TEMPLATE_TEST_CASE("pow(p, 0.5) == sqrt(p), pow(p, 2) == p * p, pow(p, -1) == 1 / p", "[poly][series]", Var<2>,
                   Var<4>) {
  constexpr int N = TestType::value;
  std::mt19937 rng(11 * N);
  for (int degree : kDegrees) {
    CAPTURE(N, degree);
    const auto p = random_poly<N>(degree, 1.7, 0.5, rng);
    CHECK(rel_diff(pow(p, 0.5), sqrt(p)) == 0.0);
    CHECK(rel_diff(pow(p, 2.0), p * p) < 1e-13);
    CHECK(rel_diff(pow(p, -1.0), reciprocal(p)) < 1e-13);
    CHECK(rel_diff(pow(p, 1.5) * pow(p, -0.5), p) < 1e-12);
    CHECK(rel_diff(pow(pow(p, 0.25), 4), p) < 1e-12);
  }
}

TEST_CASE("series of constants: scalars and degree-0 polynomials", "[poly][series]") {
  const Poly3d four(4.0);  // no degree of its own
  const auto r = sqrt(four);
  CHECK(r.degree() == -1);
  CHECK(r.constant_term() == 2.0);
  CHECK(reciprocal(four).constant_term() == 0.25);
  const auto c = sqrt(Poly3d::constant(9.0, 0));
  CHECK(c.degree() == 0);
  CHECK(c.constant_term() == 3.0);
  CHECK(constant_part(Poly3d::constant(-2.5, 3)) == -2.5);
  CHECK(constant_part(1.25) == 1.25);
  CHECK(constant_part(1.25f) == 1.25);
}

TEST_CASE("series functions throw Error outside their domain", "[poly][series][errors]") {
  const auto x = Poly2d::variable(0, 4);
  for (double p0 : {0.0, -1.0}) {
    CAPTURE(p0);
    const auto p = p0 + x;
    CHECK_THROWS_AS(sqrt(p), Error);
    CHECK_THROWS_AS(pow(p, 0.5), Error);
    CHECK_THROWS_AS(pow(p, -2.0), Error);
    CHECK_THROWS_WITH(sqrt(p), Catch::Contains("square root") && Catch::Contains("not positive"));
  }
  CHECK_THROWS_AS(reciprocal(x), Error);
  CHECK_THROWS_AS(1.0 / x, Error);
  CHECK_THROWS_WITH(reciprocal(x), Catch::Contains("zero"));
  CHECK_THROWS_AS(Poly2d(1.0) / Poly2d(0.0), Error);
  CHECK_NOTHROW(reciprocal(-1.0 + x));
}

TEST_CASE("exp(p) satisfies exp(a) exp(b) = exp(a + b) and exp(p) exp(-p) = 1", "[poly][series]") {
  const int degree = 8;
  const Poly2d a = 0.3 + Poly2d::variable(0, degree) * 0.7 - Poly2d::variable(1, degree) * 0.2;
  const Poly2d b = -1.1 + Poly2d::variable(0, degree) * Poly2d::variable(1, degree);
  const Poly2d product = exp(a) * exp(b), sum = exp(a + b), one = exp(a) * exp(-a);
  for (int i = 0; i <= degree; ++i)
    for (int j = 0; i + j <= degree; ++j) {
      CAPTURE(i, j);
      CHECK(product.coefficient({i, j}) == Approx(sum.coefficient({i, j})).epsilon(1e-12).margin(1e-14));
      CHECK(one.coefficient({i, j}) == Approx(i + j == 0 ? 1.0 : 0.0).margin(1e-13));
    }
  CHECK(exp(a).coefficient({0, 0}) == Approx(std::exp(0.3)).epsilon(1e-15));
}

TEST_CASE("sin(p)^2 + cos(p)^2 = 1 and sin(2p) = 2 sin(p) cos(p)", "[poly][series]") {
  const int degree = 9;
  const Poly2d p = 0.7 + Poly2d::variable(0, degree) * 1.3 + Poly2d::variable(0, degree) * Poly2d::variable(1, degree);
  const Poly2d one = sin(p) * sin(p) + cos(p) * cos(p);
  const Poly2d twice = sin(2.0 * p) - 2.0 * sin(p) * cos(p);
  for (int i = 0; i <= degree; ++i)
    for (int j = 0; i + j <= degree; ++j) {
      CAPTURE(i, j);
      CHECK(one.coefficient({i, j}) == Approx(i + j == 0 ? 1.0 : 0.0).margin(1e-12));
      CHECK(twice.coefficient({i, j}) == Approx(0.0).margin(1e-12));
    }
  CHECK(cos(p).coefficient({0, 0}) == Approx(std::cos(0.7)).epsilon(1e-15));
}
