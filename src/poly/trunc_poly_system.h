// Systems of truncated polynomials (the supplement's TruncPolySystem): NumOut polynomials in the
// same NumIn variables, a map from R^NumIn to R^NumOut. Composition is in composition.h.
#pragma once

#include <array>

#include "poly/trunc_poly.h"

namespace polyopt {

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
