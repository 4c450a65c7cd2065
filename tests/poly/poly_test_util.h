// Helpers shared by the tests of the polynomial engine: random polynomials and systems, and
// coefficient-wise distances between polynomials.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <type_traits>
#include <vector>

#include "poly/trunc_poly_system.h"

namespace polyopt::test {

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

inline std::size_t binomial(int n, int k) {
  if (k < 0 || k > n) return 0;
  double r = 1;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return static_cast<std::size_t>(std::llround(r));
}

inline double factorial(int n) {
  double r = 1;
  for (int i = 2; i <= n; ++i) r *= i;
  return r;
}

/// The degrees tested: all the way to kMaxDegree (in 6 variables the product table then holds
/// C(27, 12) = 17 million entries, about a second of the suite).
inline const std::vector<int> kRingDegrees = {0, 1, 3, 5, 9, kMaxDegree};

}  // namespace polyopt::test
