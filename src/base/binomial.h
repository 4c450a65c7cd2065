// The binomial coefficient, for counting monomials: there are C(n + d, n) monomials of degree at
// most d in n variables.
#pragma once

namespace polyopt {

/// C(n, k) = n! / (k! (n - k)!), 0 when k < 0 or k > n, computed as the running product
/// C(n - k + i, i) = C(n - k + i - 1, i - 1) (n - k + i) / i, which is exact in an integer T
/// (each step is a binomial coefficient) while it does not overflow; in double it never
/// overflows for the counts polyopt meets.
template <class T>
constexpr T binomial(int n, int k) {
  if (k < 0 || n < k) return T(0);
  T result = 1;
  for (int i = 1; i <= k; ++i) result = result * static_cast<T>(n - k + i) / static_cast<T>(i);
  return result;
}

}  // namespace polyopt
