// Tests of printing polynomials (src/poly/format.h): operator<< and fmt.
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
#include "poly/trunc_poly.h"
#include "poly_test_util.h"

using namespace polyopt;
using namespace polyopt::test;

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
