// Tests of the truncated polynomial engine (src/poly/trunc_poly.h, monomial_index.h, format.h):
// ring identities, truncation semantics, the graded monomial index, composition, derivatives,
// evaluation, printing and export.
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

#include "poly/format.h"
#include "poly/monomial_index.h"
#include "poly/trunc_poly.h"

using namespace polyopt;

namespace {

template <int N>
using Var = std::integral_constant<int, N>;

/// A dense polynomial with coefficients uniform in [-1, 1] (no constant term on request).
template <class S, int N>
TruncPoly<S, N> random_poly(int degree, std::mt19937& rng, bool constant = true) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto p = TruncPoly<S, N>::zero(degree);
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = static_cast<S>(u(rng));
  if (!constant) p[0] = S(0);
  return p;
}

template <class S, int I, int O>
TruncPolySystem<S, I, O> random_system(int degree, std::mt19937& rng, bool constant = true) {
  TruncPolySystem<S, I, O> s;
  for (int k = 0; k < O; ++k) s[k] = random_poly<S, I>(degree, rng, constant);
  return s;
}

template <class S, int N>
double max_abs(const TruncPoly<S, N>& p) {
  double m = 0;
  for (std::size_t i = 0; i < p.size(); ++i) m = std::max(m, std::abs(static_cast<double>(p[i])));
  return m;
}

/// Largest coefficient difference; the degrees must match (-1 degree mismatch is reported as inf).
template <class S, int N>
double max_diff(const TruncPoly<S, N>& a, const TruncPoly<S, N>& b) {
  if (a.degree() != b.degree() || a.size() != b.size()) return INFINITY;
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    m = std::max(m, std::abs(static_cast<double>(a[i]) - static_cast<double>(b[i])));
  return m;
}

/// max_diff relative to the size of the coefficients (at least 1).
template <class S, int N>
double rel_diff(const TruncPoly<S, N>& a, const TruncPoly<S, N>& b) {
  return max_diff(a, b) / std::max({1.0, max_abs(a), max_abs(b)});
}

std::size_t binomial(int n, int k) {
  if (k < 0 || k > n) return 0;
  double r = 1;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return static_cast<std::size_t>(std::llround(r));
}

double factorial(int n) {
  double r = 1;
  for (int i = 2; i <= n; ++i) r *= i;
  return r;
}

/// The degrees tested: all the way to kMaxDegree (in 6 variables the product table then holds
/// C(27, 12) = 17 million entries, about a second of the suite).
const std::vector<int> kRingDegrees = {0, 1, 3, 5, 9, kMaxDegree};

}  // namespace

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

TEST_CASE("MonomialIndex numbers the monomials in graded order", "[poly][monomial_index]") {
  for (int n = 1; n <= kMaxVars; ++n) {
    for (int degree : {0, 1, 2, 3, 5, 9, kMaxDegree}) {
      CAPTURE(n, degree);
      const MonomialIndex& idx = MonomialIndex::get(n, degree);
      REQUIRE(idx.nvars() == n);
      REQUIRE(idx.degree() == degree);
      REQUIRE(idx.size() == binomial(n + degree, n));
      REQUIRE(MonomialIndex::count(n, degree) == binomial(n + degree, n));
      for (int d = -1; d <= degree + 1; ++d) {
        CAPTURE(d);
        CHECK(idx.count_up_to(d) == (d < 0 ? 0 : binomial(n + std::min(d, degree), n)));
      }
      bool ok = true;
      std::size_t first_bad = 0;
      std::vector<int> e(n), prev(n);
      for (std::size_t i = 0; i < idx.size() && ok; ++i) {
        int sum = 0;
        for (int v = 0; v < n; ++v) sum += e[v] = idx.exponents(i)[v];
        // Round trip, degrees, graded order and descending exponents within a degree.
        if (idx.index_of(e.data()) != i || idx.degree_of(i) != sum) ok = false;
        if (i > 0) {
          if (idx.degree_of(i) < idx.degree_of(i - 1)) ok = false;
          if (idx.degree_of(i) == idx.degree_of(i - 1) &&
              !std::lexicographical_compare(e.begin(), e.end(), prev.begin(), prev.end()))
            ok = false;
          // The parent tree: x^e_i = x^e_parent * x_var, var the last variable used.
          std::vector<int> pe(n);
          for (int v = 0; v < n; ++v) pe[v] = idx.exponents(idx.parent(i))[v];
          const int var = idx.parent_var(i);
          pe[var] += 1;
          if (pe != e) ok = false;
          for (int v = var + 1; v < n; ++v)
            if (e[v] != 0) ok = false;
        }
        if (!ok) first_bad = i;
        prev = e;
      }
      CAPTURE(first_bad);
      CHECK(ok);
    }
  }
}

TEST_CASE("MonomialIndex: lower degrees are prefixes, the product table multiplies exponents",
          "[poly][monomial_index]") {
  for (int n = 1; n <= kMaxVars; ++n) {
    const MonomialIndex& hi = MonomialIndex::get(n, 9);
    for (int degree : {0, 1, 4, 8}) {
      CAPTURE(n, degree);
      const MonomialIndex& lo = MonomialIndex::get(n, degree);
      bool prefix = true;
      for (std::size_t i = 0; i < lo.size(); ++i)
        for (int v = 0; v < n; ++v)
          if (lo.exponents(i)[v] != hi.exponents(i)[v]) prefix = false;
      CHECK(prefix);
      CHECK(hi.count_up_to(degree) == lo.size());
    }
    for (int degree : {0, 3, 6}) {
      CAPTURE(n, degree);
      const MonomialIndex& idx = MonomialIndex::get(n, degree);
      bool products = true;
      for (std::size_t i = 0; i < idx.size(); ++i) {
        const std::uint32_t* row = idx.product_row(i);
        const std::size_t len = idx.count_up_to(degree - idx.degree_of(i));
        for (std::size_t j = 0; j < len; ++j)
          for (int v = 0; v < n; ++v)
            if (idx.exponents(row[j])[v] != idx.exponents(i)[v] + idx.exponents(j)[v]) products = false;
      }
      CHECK(products);
    }
  }
  // The first monomials of 3 variables, spelled out.
  const MonomialIndex& idx = MonomialIndex::get(3, 2);
  const std::vector<std::array<int, 3>> expected = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {2, 0, 0},
                                                    {1, 1, 0}, {1, 0, 1}, {0, 2, 0}, {0, 1, 1}, {0, 0, 2}};
  REQUIRE(idx.size() == expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    CAPTURE(i);
    for (int v = 0; v < 3; ++v) CHECK(idx.exponents(i)[v] == expected[i][v]);
  }
}

TEMPLATE_TEST_CASE("composition with the identity is a no-op on both sides", "[poly][compose]", Var<2>, Var<4>,
                   Var<5>) {
  constexpr int N = TestType::value;
  std::mt19937 rng(5 + N);
  for (int degree : {1, 3, 5, 7}) {
    CAPTURE(N, degree);
    const auto s = random_system<double, N, N>(degree, rng);  // with constant terms
    const auto id = TruncPolySystem<double, N, N>::identity(degree);
    const auto left = id >> s, right = s >> id;
    for (int k = 0; k < N; ++k) {
      CAPTURE(k);
      CHECK(max_diff(left[k], s[k]) == 0.0);
      CHECK(max_diff(right[k], s[k]) == 0.0);
    }
    // A scalar function composed after the identity.
    CHECK(max_diff(id >> s[0], s[0]) == 0.0);
  }
}

TEST_CASE("composition is associative for inner systems without constant terms", "[poly][compose]") {
  std::mt19937 rng(4242);
  for (int degree : {1, 3, 5, 7}) {
    CAPTURE(degree);
    const auto a = random_system<double, 3, 4>(degree, rng, false);
    const auto b = random_system<double, 4, 2>(degree, rng, false);
    const auto c = random_system<double, 2, 3>(degree, rng, true);
    const auto left = (a >> b) >> c, right = a >> (b >> c);
    for (int k = 0; k < 3; ++k) {
      CAPTURE(k);
      CHECK(left[k].degree() == degree);
      CHECK(rel_diff(left[k], right[k]) < 1e-12);
    }
  }
  // Square systems at degree 9 in 4 variables (the optics case).
  const auto a = random_system<double, 4, 4>(9, rng, false), b = random_system<double, 4, 4>(9, rng, false),
             c = random_system<double, 4, 4>(9, rng, false);
  const auto left = (a >> b) >> c, right = a >> (b >> c);
  for (int k = 0; k < 4; ++k) {
    CAPTURE(k);
    CHECK(rel_diff(left[k], right[k]) < 1e-11);
  }
}

TEST_CASE("composition agrees with evaluation: (a >> b)(x) = b(a(x)) to the truncation order", "[poly][compose]") {
  // a and b are exact polynomials of degree 2; their composition (degree 4) is exact at degree 4.
  std::mt19937 rng(31);
  auto a = random_system<double, 3, 3>(2, rng, false), b = random_system<double, 3, 3>(2, rng, true);
  for (int k = 0; k < 3; ++k) {
    a[k] = a[k].with_degree(4);
    b[k] = b[k].with_degree(4);
  }
  const auto ab = a >> b;
  const double x[3] = {0.3, -0.7, 0.45};
  double ax[3], bax[3], abx[3];
  a.evaluate(x, ax);
  b.evaluate(ax, bax);
  ab.evaluate(x, abx);
  for (int k = 0; k < 3; ++k) {
    CAPTURE(k, bax[k], abx[k]);
    CHECK(std::abs(bax[k] - abx[k]) < 1e-13);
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

TEST_CASE("operator<< and fmt print readable equations", "[poly][format]") {
  const auto x0 = Poly2d::variable(0, 3), x1 = Poly2d::variable(1, 3);
  const auto print = [](const auto& p) {
    std::ostringstream os;
    os << p;
    return os.str();
  };
  struct Case {
    Poly2d p;
    std::string text;
  };
  const std::vector<Case> cases = {
      {0.5 * x0 * x0 + x0 * x1, "0.5 * x0^2 + 1 * x0 * x1"},
      {3.0 - 2.0 * x1 + 0.25 * x0 * x1 * x1, "3 - 2 * x1 + 0.25 * x0 * x1^2"},
      {-1.5 * x0 + x1 * x1 * x1, "-1.5 * x0 + 1 * x1^3"},
      {Poly2d::zero(3), "0"},
      {Poly2d(7.0), "7"},
      {x0 * x0 * x0 - x0 * x1 * x1, "1 * x0^3 - 1 * x0 * x1^2"},
  };
  for (const auto& c : cases) {
    CHECK(print(c.p) == c.text);
    CHECK(fmt::format("{}", c.p) == c.text);
  }
  TruncPolySystem<double, 2, 2> s;
  s[0] = x0;
  s[1] = 2.0 * x1 - 1.0;
  CHECK(print(s) == "y0 = 1 * x0\ny1 = -1 + 2 * x1\n");
  CHECK(fmt::format("{}", s) == print(s));
  const PolyTerm<double, 2> t(2.0, {1, 3});
  CHECK(print(t) == "2 * x0 * x1^3");
  CHECK(fmt::format("{}", t) == "2 * x0 * x1^3");
}

TEST_CASE("a float polynomial prints its float coefficients, not their double expansion", "[poly][format]") {
  // 0.1f is 0.100000001490116..., whose shortest float text is "0.1".
  const auto p = Poly2f::variable(0, 2) * 0.1f + Poly2f::variable(1, 2) * 0.3f;
  std::ostringstream os;
  os << p;
  CHECK(os.str() == "0.1 * x0 + 0.3 * x1");
  CHECK(fmt::format("{}", p) == "0.1 * x0 + 0.3 * x1");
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

TEST_CASE("PolyTerm arithmetic", "[poly][term]") {
  const Term2d a(3.0, {2, 1}), b(-0.5, {0, 2});
  const auto ab = a * b;
  CHECK(ab.coefficient == -1.5);
  CHECK(ab.exponents == std::array<int, 2>{2, 3});
  CHECK(ab.degree() == 5);
  CHECK((a * 2.0).coefficient == 6.0);
  CHECK((2.0 * a).exponents == a.exponents);
  CHECK((-a).coefficient == -3.0);
  const double x[2] = {2.0, 3.0};
  CHECK(a.evaluate(x) == 3.0 * 4.0 * 3.0);
  const auto v = Term2d::variable(1, 4.0);
  CHECK(v.coefficient == 4.0);
  CHECK(v.exponents == std::array<int, 2>{0, 1});

  // Two terms make a polynomial of the higher degree.
  const Poly2d sum = a + b;
  CHECK(sum.degree() == 3);
  CHECK(sum.num_terms() == 2);
  CHECK(sum.coefficient({2, 1}) == 3.0);
  CHECK(sum.coefficient({0, 2}) == -0.5);
  const Poly2d diff = a - b;
  CHECK(diff.coefficient({0, 2}) == 0.5);
  // A polynomial and a term.
  const auto p = Poly2d::variable(0, 3) + 1.0;
  const Poly2d pa = p + a;
  CHECK(pa.coefficient({2, 1}) == 3.0);
  CHECK(pa.coefficient({1, 0}) == 1.0);
  CHECK((p - a).coefficient({2, 1}) == -3.0);
  const Poly2d pb = p * b;  // (x0 + 1) * -0.5 x1^2
  CHECK(pb.degree() == 3);
  CHECK(pb.num_terms() == 2);
  CHECK(pb.coefficient({1, 2}) == -0.5);
  CHECK(pb.coefficient({0, 2}) == -0.5);
  CHECK((p * a).coefficient({3, 1}) == 0.0);  // degree 4 > 3: truncated
  CHECK((p * a).coefficient({2, 1}) == 3.0);
  CHECK(max_diff(b * p, pb) == 0.0);
}

TEST_CASE("a constant without a degree times a term keeps the term", "[poly][term]") {
  // TruncPoly(2.0) takes its partner's degree in every operation; with + a term's degree does
  // (2 + 3 x0), so 2 * (3 x0) must be 6 x0 rather than lose the term.
  const Poly2d two(2.0);
  const Term2d t(3.0, {1, 0});
  const Poly2d sum = two + t;
  CHECK(sum.coefficient({1, 0}) == 3.0);
  CHECK(sum.constant_term() == 2.0);
  const Poly2d product = two * t, reversed = t * two;
  CAPTURE(product.degree(), reversed.degree());
  CHECK(product.coefficient({1, 0}) == 6.0);
  CHECK(reversed.coefficient({1, 0}) == 6.0);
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
