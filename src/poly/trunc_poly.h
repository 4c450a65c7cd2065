// Truncated multivariate polynomials (the supplement's PolyTerm, TruncPoly, TruncPolySystem).
//
// A TruncPoly<Scalar, N> holds every coefficient of degree <= its truncation degree, densely, in
// the graded order of MonomialIndex. Every operation truncates at the working degree: the lower
// of its operands' degrees, since nothing is known above it. Constants made from scalars (and
// default-constructed polynomials) have no degree of their own (degree() == -1) and take their
// partner's. See docs/poly-engine.md for the representation and its costs.
#pragma once

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <ostream>
#include <vector>

#include "poly/monomial_index.h"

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

// --- Systems ---------------------------------------------------------------------------------

/// NumOut truncated polynomials in NumIn variables: a map from R^NumIn to R^NumOut.
template <class Scalar, int NumIn, int NumOut>
class TruncPolySystem {
 public:
  using Poly = TruncPoly<Scalar, NumIn>;
  using scalar_type = Scalar;
  static constexpr int num_in = NumIn;
  static constexpr int num_out = NumOut;

  TruncPolySystem() = default;
  explicit TruncPolySystem(int degree) {
    for (auto& p : equations_) p = Poly::zero(degree);
  }
  /// The identity map (NumOut <= NumIn: output i = x_i), truncated at `degree`.
  static TruncPolySystem identity(int degree) {
    static_assert(NumOut <= NumIn, "identity needs as many inputs as outputs");
    TruncPolySystem s;
    for (int i = 0; i < NumOut; ++i) s.equations_[i] = Poly::variable(i, degree);
    return s;
  }

  Poly& operator[](int i) { return equations_[i]; }
  const Poly& operator[](int i) const { return equations_[i]; }
  /// The lowest truncation degree among the equations.
  int degree() const {
    int d = -1;
    for (const auto& p : equations_)
      if (p.degree() >= 0) d = d < 0 ? p.degree() : std::min(d, p.degree());
    return d;
  }
  TruncPolySystem truncated(int degree) const {
    TruncPolySystem s;
    for (int i = 0; i < NumOut; ++i) s.equations_[i] = equations_[i].truncated(degree);
    return s;
  }
  std::size_t num_terms() const {
    std::size_t n = 0;
    for (const auto& p : equations_) n += p.num_terms();
    return n;
  }

  /// out[i] = equation i at `in`; every monomial is computed once and shared by all equations.
  void evaluate(const Scalar* in, Scalar* out) const { evaluate_as<Scalar>(in, out); }
  /// The same with the monomials and sums in double.
  template <class In, class Out>
  void evaluate_double(const In* in, Out* out) const {
    double xd[NumIn], yd[NumOut];
    for (int v = 0; v < NumIn; ++v) xd[v] = static_cast<double>(in[v]);
    evaluate_as<double>(xd, yd);
    for (int k = 0; k < NumOut; ++k) out[k] = static_cast<Out>(yd[k]);
  }
  template <class Acc>
  void evaluate_as(const Acc* x, Acc* out) const {
    std::size_t n = 0;
    for (const auto& p : equations_) n = std::max(n, p.size());
    const auto& idx = MonomialIndex::get(NumIn, std::max(0, static_cast<int>(max_degree())));
    thread_local std::vector<Acc> monomial;
    monomial.resize(n);
    monomial[0] = Acc(1);
    for (std::size_t i = 1; i < n; ++i) monomial[i] = monomial[idx.parent(i)] * x[idx.parent_var(i)];
    for (int k = 0; k < NumOut; ++k) {
      const Poly& p = equations_[k];
      Acc sum = Acc(0);
      for (std::size_t i = 0; i < p.size(); ++i) sum += static_cast<Acc>(p[i]) * monomial[i];
      out[k] = sum;
    }
  }
  /// Jacobian at `x`: J[i][j] = d out_i / d x_j.
  std::array<std::array<Scalar, NumIn>, NumOut> jacobian(const Scalar* x) const {
    std::array<std::array<Scalar, NumIn>, NumOut> J{};
    for (int i = 0; i < NumOut; ++i)
      for (int j = 0; j < NumIn; ++j) J[i][j] = equations_[i].derivative(j).evaluate(x);
    return J;
  }

  template <class To>
  TruncPolySystem<To, NumIn, NumOut> cast() const {
    TruncPolySystem<To, NumIn, NumOut> s;
    for (int i = 0; i < NumOut; ++i) s[i] = equations_[i].template cast<To>();
    return s;
  }

  TruncPolySystem& operator+=(const TruncPolySystem& b) {
    for (int i = 0; i < NumOut; ++i) equations_[i] += b.equations_[i];
    return *this;
  }
  TruncPolySystem& operator-=(const TruncPolySystem& b) {
    for (int i = 0; i < NumOut; ++i) equations_[i] -= b.equations_[i];
    return *this;
  }
  TruncPolySystem& operator*=(Scalar s) {
    for (auto& p : equations_) p *= s;
    return *this;
  }
  bool operator==(const TruncPolySystem& b) const { return equations_ == b.equations_; }

 private:
  int max_degree() const {
    int d = 0;
    for (const auto& p : equations_) d = std::max(d, p.degree());
    return d;
  }
  std::array<Poly, NumOut> equations_;
};

template <class S, int I, int O>
TruncPolySystem<S, I, O> operator+(TruncPolySystem<S, I, O> a, const TruncPolySystem<S, I, O>& b) {
  return a += b;
}
template <class S, int I, int O>
TruncPolySystem<S, I, O> operator-(TruncPolySystem<S, I, O> a, const TruncPolySystem<S, I, O>& b) {
  return a -= b;
}
template <class S, int I, int O>
TruncPolySystem<S, I, O> operator*(TruncPolySystem<S, I, O> a, S s) {
  return a *= s;
}
template <class S, int I, int O>
TruncPolySystem<S, I, O> operator*(S s, TruncPolySystem<S, I, O> a) {
  return a *= s;
}

/// Substitutes the equations of `inner` (polynomials in NumIn variables) for the variables of
/// `p` (a polynomial in M variables): p(inner_0, ..., inner_{M-1}), truncated at the working
/// degree. Exact as a Taylor expansion when the inner equations have no constant terms.
template <class S, int NumIn, int M, class InnerPoly>
TruncPoly<S, NumIn> substitute(const TruncPoly<S, M>& p, const InnerPoly* inner) {
  using Poly = TruncPoly<S, NumIn>;
  int degree = std::max(p.degree(), 0);
  for (int v = 0; v < M; ++v)
    if (inner[v].degree() >= 0) degree = std::min(degree, inner[v].degree());
  if (p.degree() < 0) degree = inner[0].degree() >= 0 ? inner[0].degree() : 0;
  const auto& idx = MonomialIndex::get(M, std::max(p.degree(), 0));
  // Depth-first over the monomial tree (each monomial = its parent times one variable), keeping
  // only the current path of powers: every product is computed once, memory stays O(degree).
  // A subtree is visited only if some monomial in it has a non-zero coefficient.
  const std::size_t n = p.size();
  std::vector<char> needed(n, 0);
  for (std::size_t i = n; i-- > 0;) {
    if (p[i] != S(0)) needed[i] = 1;
    if (needed[i] && i > 0) needed[idx.parent(i)] = 1;
  }
  Poly result = Poly::constant(p[0], degree);
  if (n == 1) return result;
  std::array<Poly, M> factors;
  for (int v = 0; v < M; ++v) factors[v] = inner[v].truncated(degree);
  std::vector<Poly> stack(static_cast<std::size_t>(idx.degree()) + 1);
  stack[0] = Poly::constant(S(1), degree);
  int e[kMaxVars] = {};
  // Iterative DFS: visit(m, depth) tries children m * x_v for v >= last variable of m.
  struct Frame {
    int last_var;
    int next_var;
  };
  std::vector<Frame> frames;
  frames.push_back({0, 0});
  while (!frames.empty()) {
    Frame& f = frames.back();
    const int depth = static_cast<int>(frames.size()) - 1;
    if (f.next_var >= M || depth >= idx.degree()) {
      if (depth > 0) e[f.last_var] -= 1;
      frames.pop_back();
      continue;
    }
    const int v = f.next_var++;
    e[v] += 1;
    const std::size_t child = idx.index_of(e);
    if (!needed[child]) {
      e[v] -= 1;
      continue;
    }
    Poly& power = stack[depth + 1];
    power = stack[depth] * factors[v];
    if (p[child] != S(0)) {
      Poly term = power;
      term *= p[child];
      result += term;
    }
    frames.push_back({v, v});
  }
  return result;
}

/// Composition, read left to right: (a >> b)(x) = b(a(x)), "apply a, then b".
template <class S, int I, int M, int O>
TruncPolySystem<S, I, O> operator>>(const TruncPolySystem<S, I, M>& a, const TruncPolySystem<S, M, O>& b) {
  TruncPolySystem<S, I, O> r;
  const TruncPoly<S, I>* inner = &a[0];
  for (int k = 0; k < O; ++k) r[k] = substitute<S, I, M>(b[k], inner);
  return r;
}

/// Composition with a scalar function of the ray (a modulation polynomial).
template <class S, int I, int M>
TruncPoly<S, I> operator>>(const TruncPolySystem<S, I, M>& a, const TruncPoly<S, M>& b) {
  return substitute<S, I, M>(b, &a[0]);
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

#define POLYOPT_TYPES_N(n)                \
  using Term##n##f = PolyTerm<float, n>;  \
  using Term##n##d = PolyTerm<double, n>; \
  using Poly##n##f = TruncPoly<float, n>; \
  using Poly##n##d = TruncPoly<double, n>;
POLYOPT_TYPES_N(1)
POLYOPT_TYPES_N(2)
POLYOPT_TYPES_N(3)
POLYOPT_TYPES_N(4)
POLYOPT_TYPES_N(5)
POLYOPT_TYPES_N(6)
#undef POLYOPT_TYPES_N

#define POLYOPT_SYSTEM(i, o)                            \
  using System##i##o##f = TruncPolySystem<float, i, o>; \
  using System##i##o##d = TruncPolySystem<double, i, o>;
POLYOPT_SYSTEM(1, 1)
POLYOPT_SYSTEM(2, 2)
POLYOPT_SYSTEM(3, 3)
POLYOPT_SYSTEM(4, 1)
POLYOPT_SYSTEM(4, 2)
POLYOPT_SYSTEM(4, 4)
POLYOPT_SYSTEM(5, 1)
POLYOPT_SYSTEM(5, 2)
POLYOPT_SYSTEM(5, 4)
POLYOPT_SYSTEM(5, 5)
POLYOPT_SYSTEM(6, 6)
#undef POLYOPT_SYSTEM

}  // namespace polyopt
