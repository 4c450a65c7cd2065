// Tests of the graded monomial index (src/poly/monomial_index.h): the order, the prefixes of
// lower degrees and the product table.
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

#include "poly/monomial_index.h"
#include "poly_test_util.h"

using namespace polyopt;
using namespace polyopt::test;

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
