// Tests of monomials (src/poly/poly_term.h) and their products with polynomials.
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

#include "poly/poly_term.h"
#include "poly/trunc_poly.h"
#include "poly_test_util.h"

using namespace polyopt;
using namespace polyopt::test;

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
