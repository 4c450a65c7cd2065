// Tests of composition (src/poly/composition.h): identities, associativity and agreement with
// evaluating one system after the other.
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
#include "poly_test_util.h"

using namespace polyopt;
using namespace polyopt::test;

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
