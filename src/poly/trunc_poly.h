// Truncated multivariate polynomials (the supplement's TruncPoly).
//
// A TruncPoly<Scalar, N> holds every coefficient of degree <= its truncation degree, densely, in
// the graded order of MonomialIndex. Every operation truncates at the working degree: the lower
// of its operands' degrees, since nothing is known above it. Constants made from scalars (and
// default-constructed polynomials) have no degree of their own (degree() == -1) and take their
// partner's. See docs/poly-engine.md for the representation and its costs.
//
// Terms are in poly_term.h, systems of polynomials in trunc_poly_system.h, and composition (one
// system substituted into another) in composition.h.
#pragma once

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <ostream>
#include <vector>

#include "poly/monomial_index.h"
#include "poly/poly_term.h"

namespace polyopt {

template <class Scalar, int N>
class TruncPoly {
  static_assert(N >= 1 && N <= kMaxVars, "1 to 6 variables");

 public:
  using scalar_type = Scalar;
  static constexpr int num_vars = N;

  /// The constant 0, without a degree of its own.
  TruncPoly() : coefficients_(1, Scalar(0)) {}
  /// The constant `c`, without a degree of its own (it takes its partner's in every operation).
  TruncPoly(Scalar c) : coefficients_(1, c) {}  // NOLINT: implicit, so scalars mix with polynomials
  /// The zero polynomial truncated at `degree`.
  static TruncPoly zero(int degree) { return TruncPoly(degree, Scalar(0)); }
  static TruncPoly constant(Scalar c, int degree) { return TruncPoly(degree, c); }
  /// x_var + offset, truncated at `degree`.
  static TruncPoly variable(int var, int degree, Scalar offset = 0) {
    TruncPoly p(degree, offset);
    if (degree >= 1) p.coefficients_[1 + var] = 1;  // degree-1 monomials are x0..x_{N-1}, in order
    return p;
  }
  /// A single term, truncated at `degree` (dropped if above it).
  TruncPoly(const PolyTerm<Scalar, N>& term, int degree) : TruncPoly(degree, Scalar(0)) { add(term); }

  int degree() const { return degree_; }
  std::size_t size() const { return coefficients_.size(); }
  const MonomialIndex& index() const { return MonomialIndex::get(N, std::max(degree_, 0)); }
  Scalar* data() { return coefficients_.data(); }
  const Scalar* data() const { return coefficients_.data(); }
  Scalar operator[](std::size_t i) const { return coefficients_[i]; }
  Scalar& operator[](std::size_t i) { return coefficients_[i]; }
  Scalar constant_term() const { return coefficients_[0]; }

  /// Adds a term (ignored when above the truncation degree).
  TruncPoly& add(const PolyTerm<Scalar, N>& term) {
    const int d = term.degree();
    if (degree_ < 0) {
      if (d == 0) {
        coefficients_[0] += term.coefficient;
        return *this;
      }
      promote(d);
    }
    if (d > degree_) return *this;
    coefficients_[index().index_of(term.exponents.data())] += term.coefficient;
    return *this;
  }
  Scalar coefficient(const std::array<int, N>& e) const {
    int d = 0;
    for (int x : e) d += x;
    if (d > std::max(degree_, 0)) return Scalar(0);
    return coefficients_[index().index_of(e.data())];
  }
  /// The non-zero terms in graded order.
  std::vector<PolyTerm<Scalar, N>> terms() const {
    std::vector<PolyTerm<Scalar, N>> out;
    const auto& idx = index();
    for (std::size_t i = 0; i < size(); ++i) {
      if (coefficients_[i] == Scalar(0)) continue;
      PolyTerm<Scalar, N> t;
      t.coefficient = coefficients_[i];
      for (int v = 0; v < N; ++v) t.exponents[v] = idx.exponents(i)[v];
      out.push_back(t);
    }
    return out;
  }
  std::size_t num_terms() const {
    return static_cast<std::size_t>(
        std::count_if(coefficients_.begin(), coefficients_.end(), [](Scalar c) { return c != Scalar(0); }));
  }
  /// Highest degree with a non-zero coefficient (-1 for the zero polynomial).
  int max_term_degree() const {
    const auto& idx = index();
    for (std::size_t i = size(); i-- > 0;)
      if (coefficients_[i] != Scalar(0)) return idx.degree_of(i);
    return -1;
  }

  /// This polynomial truncated at `degree` (never raises the degree).
  TruncPoly truncated(int degree) const {
    if (degree_ >= 0 && degree >= degree_) return *this;
    TruncPoly p(degree, Scalar(0));
    std::copy_n(coefficients_.begin(), std::min(size(), p.size()), p.coefficients_.begin());
    return p;
  }
  /// The same coefficients with truncation degree `degree`: higher or lower (new ones are zero).
  TruncPoly with_degree(int degree) const {
    TruncPoly p(degree, Scalar(0));
    std::copy_n(coefficients_.begin(), std::min(size(), p.size()), p.coefficients_.begin());
    return p;
  }

  TruncPoly& operator+=(const TruncPoly& b) { return accumulate(b, Scalar(1)); }
  TruncPoly& operator-=(const TruncPoly& b) { return accumulate(b, Scalar(-1)); }
  TruncPoly& operator*=(Scalar s) {
    for (auto& c : coefficients_) c *= s;
    return *this;
  }
  TruncPoly& operator+=(Scalar s) {
    coefficients_[0] += s;
    return *this;
  }
  TruncPoly& operator-=(Scalar s) {
    coefficients_[0] -= s;
    return *this;
  }
  TruncPoly operator-() const {
    TruncPoly p = *this;
    for (auto& c : p.coefficients_) c = -c;
    return p;
  }

  /// r += a * b, truncated at r's degree (a and b may have any degree >= r's, or none).
  static void multiply_add(const TruncPoly& a, const TruncPoly& b, TruncPoly& r) {
    if (r.degree_ < 0) {
      r.coefficients_[0] += a.coefficients_[0] * b.coefficients_[0];
      return;
    }
    const int D = r.degree_;
    const auto& idx = r.index();
    const std::size_t na = std::min(a.size(), r.size()), nb = std::min(b.size(), r.size());
    // Products walk the non-zero coefficients only: optical systems are sparse (a rotationally
    // symmetric lens zeroes about three quarters of the terms).
    thread_local std::vector<std::uint32_t> nonzero_b;
    nonzero_b.clear();
    for (std::size_t j = 0; j < nb; ++j)
      if (b.coefficients_[j] != Scalar(0)) nonzero_b.push_back(static_cast<std::uint32_t>(j));
    Scalar* out = r.coefficients_.data();
    for (std::size_t i = 0; i < na; ++i) {
      const Scalar ai = a.coefficients_[i];
      if (ai == Scalar(0)) continue;
      const std::uint32_t* row = idx.product_row(i);
      const std::size_t limit = idx.count_up_to(D - idx.degree_of(i));
      for (std::uint32_t j : nonzero_b) {
        if (j >= limit) break;
        out[row[j]] += ai * b.coefficients_[j];
      }
    }
  }

  /// Value at `x` (N values), accumulated in Scalar.
  Scalar evaluate(const Scalar* x) const { return evaluate_as<Scalar>(x); }
  /// Value at `x` with the monomials and the sum in double, whatever Scalar is.
  template <class In>
  double evaluate_double(const In* x) const {
    double xd[N];
    for (int v = 0; v < N; ++v) xd[v] = static_cast<double>(x[v]);
    return evaluate_as<double>(xd);
  }
  template <class Acc>
  Acc evaluate_as(const Acc* x) const {
    if (degree_ <= 0) return static_cast<Acc>(coefficients_[0]);
    const auto& idx = index();
    thread_local std::vector<Acc> monomial;
    monomial.resize(size());
    monomial[0] = Acc(1);
    Acc sum = static_cast<Acc>(coefficients_[0]);
    for (std::size_t i = 1; i < size(); ++i) {
      monomial[i] = monomial[idx.parent(i)] * x[idx.parent_var(i)];
      sum += static_cast<Acc>(coefficients_[i]) * monomial[i];
    }
    return sum;
  }

  /// Partial derivative with respect to x_var; its degree is one less (exact up to there).
  TruncPoly derivative(int var) const {
    if (degree_ < 0) return TruncPoly();
    if (degree_ == 0) return zero(0);
    TruncPoly p(degree_ - 1, Scalar(0));
    const auto& idx = index();
    const auto& lower = p.index();
    int e[kMaxVars];
    for (std::size_t i = 0; i < size(); ++i) {
      if (coefficients_[i] == Scalar(0)) continue;
      const std::uint8_t* ei = idx.exponents(i);
      if (ei[var] == 0) continue;
      for (int v = 0; v < N; ++v) e[v] = ei[v];
      e[var] -= 1;
      p.coefficients_[lower.index_of(e)] += coefficients_[i] * Scalar(ei[var]);
    }
    return p;
  }

  template <class To>
  TruncPoly<To, N> cast() const {
    TruncPoly<To, N> p = TruncPoly<To, N>::zero(std::max(degree_, 0));
    if (degree_ < 0) return TruncPoly<To, N>(static_cast<To>(coefficients_[0]));
    for (std::size_t i = 0; i < size(); ++i) p[i] = static_cast<To>(coefficients_[i]);
    return p;
  }

  bool operator==(const TruncPoly& b) const { return degree_ == b.degree_ && coefficients_ == b.coefficients_; }
  bool operator!=(const TruncPoly& b) const { return !(*this == b); }

  /// The working degree of an operation on a and b.
  static int common_degree(const TruncPoly& a, const TruncPoly& b) {
    if (a.degree_ < 0) return b.degree_;
    if (b.degree_ < 0) return a.degree_;
    return std::min(a.degree_, b.degree_);
  }

 private:
  TruncPoly(int degree, Scalar c) : degree_(degree) {
    assert(degree >= 0 && degree <= kMaxDegree);
    coefficients_.assign(MonomialIndex::count(N, degree), Scalar(0));
    coefficients_[0] = c;
  }
  void promote(int degree) {
    degree_ = degree;
    coefficients_.resize(MonomialIndex::count(N, degree), Scalar(0));
  }
  TruncPoly& accumulate(const TruncPoly& b, Scalar sign) {
    const int d = common_degree(*this, b);
    if (d >= 0 && degree_ != d) *this = degree_ < 0 ? with_degree(d) : truncated(d);
    const std::size_t n = std::min(size(), b.size());
    for (std::size_t i = 0; i < n; ++i) coefficients_[i] += sign * b.coefficients_[i];
    return *this;
  }

  int degree_ = -1;
  std::vector<Scalar> coefficients_;
};

// --- Arithmetic between polynomials, terms and scalars --------------------------------------

template <class S, int N>
TruncPoly<S, N> operator+(TruncPoly<S, N> a, const TruncPoly<S, N>& b) {
  return a += b;
}
template <class S, int N>
TruncPoly<S, N> operator-(TruncPoly<S, N> a, const TruncPoly<S, N>& b) {
  return a -= b;
}
template <class S, int N>
TruncPoly<S, N> operator*(const TruncPoly<S, N>& a, const TruncPoly<S, N>& b) {
  const int d = TruncPoly<S, N>::common_degree(a, b);
  TruncPoly<S, N> r = d < 0 ? TruncPoly<S, N>() : TruncPoly<S, N>::zero(d);
  TruncPoly<S, N>::multiply_add(a, b, r);
  return r;
}
template <class S, int N>
TruncPoly<S, N>& operator*=(TruncPoly<S, N>& a, const TruncPoly<S, N>& b) {
  return a = a * b;
}

// Scalars given as double mix with float polynomials and vice versa, so the optics formulas can
// be written once for every number type.
#define POLYOPT_SCALAR_OPS(T)                                \
  template <class S, int N>                                  \
  TruncPoly<S, N> operator+(TruncPoly<S, N> a, T s) {        \
    return a += S(s);                                        \
  }                                                          \
  template <class S, int N>                                  \
  TruncPoly<S, N> operator+(T s, TruncPoly<S, N> a) {        \
    return a += S(s);                                        \
  }                                                          \
  template <class S, int N>                                  \
  TruncPoly<S, N> operator-(TruncPoly<S, N> a, T s) {        \
    return a -= S(s);                                        \
  }                                                          \
  template <class S, int N>                                  \
  TruncPoly<S, N> operator-(T s, const TruncPoly<S, N>& a) { \
    return (-a) += S(s);                                     \
  }                                                          \
  template <class S, int N>                                  \
  TruncPoly<S, N> operator*(TruncPoly<S, N> a, T s) {        \
    return a *= S(s);                                        \
  }                                                          \
  template <class S, int N>                                  \
  TruncPoly<S, N> operator*(T s, TruncPoly<S, N> a) {        \
    return a *= S(s);                                        \
  }                                                          \
  template <class S, int N>                                  \
  TruncPoly<S, N> operator/(TruncPoly<S, N> a, T s) {        \
    return a *= S(1) / S(s);                                 \
  }
POLYOPT_SCALAR_OPS(double)
POLYOPT_SCALAR_OPS(float)
POLYOPT_SCALAR_OPS(int)
#undef POLYOPT_SCALAR_OPS

template <class S, int N>
TruncPoly<S, N> operator+(TruncPoly<S, N> a, const PolyTerm<S, N>& t) {
  return a.add(t);
}
template <class S, int N>
TruncPoly<S, N> operator+(const PolyTerm<S, N>& t, TruncPoly<S, N> a) {
  return a.add(t);
}
template <class S, int N>
TruncPoly<S, N> operator-(TruncPoly<S, N> a, const PolyTerm<S, N>& t) {
  return a.add(-t);
}
/// Two terms make a polynomial truncated at the higher of their degrees.
template <class S, int N>
TruncPoly<S, N> operator+(const PolyTerm<S, N>& a, const PolyTerm<S, N>& b) {
  TruncPoly<S, N> p(a, std::max(a.degree(), b.degree()));
  return p.add(b);
}
template <class S, int N>
TruncPoly<S, N> operator-(const PolyTerm<S, N>& a, const PolyTerm<S, N>& b) {
  TruncPoly<S, N> p(a, std::max(a.degree(), b.degree()));
  return p.add(-b);
}
template <class S, int N>
TruncPoly<S, N> operator*(const TruncPoly<S, N>& a, const PolyTerm<S, N>& t) {
  // A constant without a degree keeps the term: the product is truncated at the term's degree.
  return a * TruncPoly<S, N>(t, a.degree() < 0 ? t.degree() : a.degree());
}
template <class S, int N>
TruncPoly<S, N> operator*(const PolyTerm<S, N>& t, const TruncPoly<S, N>& a) {
  return a * t;
}

/// Integer power (non-negative exponents; see series.h for negative ones).
template <class S, int N>
TruncPoly<S, N> pow(const TruncPoly<S, N>& p, int exponent) {
  assert(exponent >= 0);
  TruncPoly<S, N> result(S(1));
  TruncPoly<S, N> base = p;
  while (exponent > 0) {
    if (exponent & 1) result = result * base;
    exponent >>= 1;
    if (exponent > 0) base = base * base;
  }
  return result.degree() < 0 && p.degree() >= 0 ? result.with_degree(p.degree()) : result;
}

// --- Data export: the supplement's flat, contiguous layout -----------------------------------

/// The non-zero terms of `p`, coefficients in one array and exponents (N per term) in another.
template <class S, int N, class C, class E>
void export_terms(const TruncPoly<S, N>& p, std::vector<C>& coefficients, std::vector<E>& exponents) {
  const auto& idx = p.index();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] == S(0)) continue;
    coefficients.push_back(static_cast<C>(p[i]));
    for (int v = 0; v < N; ++v) exponents.push_back(static_cast<E>(idx.exponents(i)[v]));
  }
}

// --- Predefined types, as the supplement names them ------------------------------------------

#define POLYOPT_POLY_TYPES_N(n)           \
  using Poly##n##f = TruncPoly<float, n>; \
  using Poly##n##d = TruncPoly<double, n>;
POLYOPT_POLY_TYPES_N(1)
POLYOPT_POLY_TYPES_N(2)
POLYOPT_POLY_TYPES_N(3)
POLYOPT_POLY_TYPES_N(4)
POLYOPT_POLY_TYPES_N(5)
POLYOPT_POLY_TYPES_N(6)
#undef POLYOPT_POLY_TYPES_N

}  // namespace polyopt
