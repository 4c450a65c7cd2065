// Readable equations: operator<< and fmt formatters print "0.5 * x0^2 + 1 * x0 * x1".
#pragma once

#include <fmt/format.h>
#include <fmt/ostream.h>

#include <cstddef>
#include <ostream>
#include <sstream>

#include "poly/trunc_poly_system.h"

namespace polyopt {

/// Writes a sum of terms as "0.5 * x0^2 + 1 * x0 * x1 - 2 * x3": `coefficient(t)` and
/// `exponent(t, v)` for term t < num_terms and variable v < num_vars; "0" when there are none.
/// Each coefficient is printed in its own type's precision: a float 0.1 prints as 0.1.
template <class CoefficientFn, class ExponentFn>
std::ostream& write_terms(std::ostream& os, std::size_t num_terms, int num_vars, CoefficientFn&& coefficient,
                          ExponentFn&& exponent) {
  if (num_terms == 0) return os << "0";
  for (std::size_t t = 0; t < num_terms; ++t) {
    auto c = coefficient(t);
    if (t > 0) {
      os << (c < 0 ? " - " : " + ");
      c = c < 0 ? -c : c;
    }
    os << fmt::format("{}", c);
    for (int v = 0; v < num_vars; ++v) {
      const int e = exponent(t, v);
      if (e == 0) continue;
      os << " * x" << v;
      if (e > 1) os << "^" << e;
    }
  }
  return os;
}

template <class S, int N>
std::ostream& operator<<(std::ostream& os, const TruncPoly<S, N>& p) {
  const auto terms = p.terms();
  return write_terms(
      os, terms.size(), N, [&](std::size_t t) { return terms[t].coefficient; },
      [&](std::size_t t, int v) { return terms[t].exponents[v]; });
}

template <class S, int I, int O>
std::ostream& operator<<(std::ostream& os, const TruncPolySystem<S, I, O>& s) {
  for (int k = 0; k < O; ++k) os << "y" << k << " = " << s[k] << "\n";
  return os;
}

template <class S, int N>
std::ostream& operator<<(std::ostream& os, const PolyTerm<S, N>& t) {
  return os << TruncPoly<S, N>(t, t.degree());
}

}  // namespace polyopt

template <class S, int N>
struct fmt::formatter<polyopt::TruncPoly<S, N>> : fmt::ostream_formatter {};
template <class S, int I, int O>
struct fmt::formatter<polyopt::TruncPolySystem<S, I, O>> : fmt::ostream_formatter {};
template <class S, int N>
struct fmt::formatter<polyopt::PolyTerm<S, N>> : fmt::ostream_formatter {};
