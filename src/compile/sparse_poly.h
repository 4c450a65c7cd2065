// The compiled form of a polynomial: its non-zero terms only, laid out flat (the supplement's
// "Data export"), whatever the number of variables. This is what the blob stores and what the
// OpenCL emitter and the CPU evaluator read.
#pragma once

#include <cstdint>
#include <vector>

#include "poly/format.h"
#include "poly/trunc_poly.h"

namespace polyopt {

struct SparsePoly {
  int num_vars = 4;
  std::vector<double> coefficients;     ///< one per term
  std::vector<std::uint8_t> exponents;  ///< num_vars per term, term after term

  std::size_t num_terms() const { return coefficients.size(); }
  const std::uint8_t* term_exponents(std::size_t t) const { return &exponents[t * num_vars]; }
  int max_degree() const {
    int d = 0;
    for (std::size_t t = 0; t < num_terms(); ++t) {
      int s = 0;
      for (int v = 0; v < num_vars; ++v) s += term_exponents(t)[v];
      d = std::max(d, s);
    }
    return d;
  }
  /// Straightforward evaluation in double (the reference for faster evaluators).
  double evaluate(const double* x) const {
    double sum = 0;
    for (std::size_t t = 0; t < num_terms(); ++t) {
      double m = coefficients[t];
      for (int v = 0; v < num_vars; ++v)
        for (int k = 0; k < term_exponents(t)[v]; ++k) m *= x[v];
      sum += m;
    }
    return sum;
  }
  bool operator==(const SparsePoly& o) const {
    return num_vars == o.num_vars && coefficients == o.coefficients && exponents == o.exponents;
  }

  template <class S, int N>
  static SparsePoly from(const TruncPoly<S, N>& p) {
    SparsePoly s;
    s.num_vars = N;
    export_terms(p, s.coefficients, s.exponents);
    return s;
  }
};

/// The terms as the polynomial's operator<< writes them: "0.5 * x0^2 + 1 * x0 * x1".
inline std::ostream& operator<<(std::ostream& os, const SparsePoly& p) {
  return write_terms(
      os, p.num_terms(), p.num_vars, [&](std::size_t t) { return p.coefficients[t]; },
      [&](std::size_t t, int v) { return static_cast<int>(p.term_exponents(t)[v]); });
}

}  // namespace polyopt
