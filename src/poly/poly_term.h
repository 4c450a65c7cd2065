// A monomial of the truncated polynomial engine (the supplement's PolyTerm): a coefficient and
// one exponent per variable. Terms build polynomials (trunc_poly.h) and print them (format.h).
#pragma once

#include <array>

namespace polyopt {

/// A monomial: a coefficient and one non-negative exponent per variable.
template <class Scalar, int N>
struct PolyTerm {
  Scalar coefficient = 0;
  std::array<int, N> exponents{};

  PolyTerm() = default;
  PolyTerm(Scalar c, std::array<int, N> e) : coefficient(c), exponents(e) {}
  int degree() const {
    int d = 0;
    for (int e : exponents) d += e;
    return d;
  }
  /// The term x_var with coefficient c.
  static PolyTerm variable(int var, Scalar c = 1) {
    PolyTerm t;
    t.coefficient = c;
    t.exponents[var] = 1;
    return t;
  }
  Scalar evaluate(const Scalar* x) const {
    Scalar v = coefficient;
    for (int i = 0; i < N; ++i)
      for (int k = 0; k < exponents[i]; ++k) v *= x[i];
    return v;
  }
};

template <class Scalar, int N>
PolyTerm<Scalar, N> operator*(const PolyTerm<Scalar, N>& a, const PolyTerm<Scalar, N>& b) {
  PolyTerm<Scalar, N> t;
  t.coefficient = a.coefficient * b.coefficient;
  for (int i = 0; i < N; ++i) t.exponents[i] = a.exponents[i] + b.exponents[i];
  return t;
}
template <class Scalar, int N>
PolyTerm<Scalar, N> operator*(const PolyTerm<Scalar, N>& a, Scalar s) {
  return {a.coefficient * s, a.exponents};
}
template <class Scalar, int N>
PolyTerm<Scalar, N> operator*(Scalar s, const PolyTerm<Scalar, N>& a) {
  return {a.coefficient * s, a.exponents};
}
template <class Scalar, int N>
PolyTerm<Scalar, N> operator-(const PolyTerm<Scalar, N>& a) {
  return {-a.coefficient, a.exponents};
}

#define POLYOPT_TERM_TYPES_N(n)          \
  using Term##n##f = PolyTerm<float, n>; \
  using Term##n##d = PolyTerm<double, n>;
POLYOPT_TERM_TYPES_N(1)
POLYOPT_TERM_TYPES_N(2)
POLYOPT_TERM_TYPES_N(3)
POLYOPT_TERM_TYPES_N(4)
POLYOPT_TERM_TYPES_N(5)
POLYOPT_TERM_TYPES_N(6)
#undef POLYOPT_TERM_TYPES_N

}  // namespace polyopt
