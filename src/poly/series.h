// Power-series functions of truncated polynomials: f(p) for p with a constant term p0 where f is
// analytic, as the Taylor series of f about p0 in q = p - p0. Because q has no constant term,
// q^k starts at degree k and the series is exact up to the working degree after `degree` terms.
// These let the optics formulas (square roots, divisions) be written once for double and for
// polynomials, so every element's expansion is derived automatically at any degree.
#pragma once

#include <cmath>
#include <vector>

#include "base/error.h"
#include "poly/trunc_poly.h"

namespace polyopt {

/// sum_k f[k] (p - p0)^k, where f[k] are the Taylor coefficients of f about p0 = p's constant.
template <class S, int N>
TruncPoly<S, N> compose_series(const TruncPoly<S, N>& p, const std::vector<double>& f) {
  if (p.degree() < 0) return TruncPoly<S, N>(S(f.empty() ? 0 : f[0]));
  const int D = p.degree();
  TruncPoly<S, N> q = p;
  q[0] = S(0);
  TruncPoly<S, N> result = TruncPoly<S, N>::constant(S(f.empty() ? 0 : f[0]), D);
  TruncPoly<S, N> power = q;
  for (int k = 1; k <= D && k < static_cast<int>(f.size()); ++k) {
    if (k > 1) power = power * q;
    TruncPoly<S, N> term = power;
    term *= S(f[k]);
    result += term;
  }
  return result;
}

namespace series {
/// Taylor coefficients of 1/x about x0.
inline std::vector<double> reciprocal(double x0, int degree) {
  std::vector<double> f(degree + 1);
  double c = 1.0 / x0;
  for (int k = 0; k <= degree; ++k, c *= -1.0 / x0) f[k] = c;
  return f;
}
/// Taylor coefficients of x^a about x0 (binomial series).
inline std::vector<double> power(double x0, double a, int degree) {
  std::vector<double> f(degree + 1);
  double c = std::pow(x0, a);
  for (int k = 0; k <= degree; ++k) {
    f[k] = c;
    c *= (a - k) / ((k + 1) * x0);
  }
  return f;
}
/// Taylor coefficients of exp(x) about x0: exp(x0) / k!.
inline std::vector<double> exponential(double x0, int degree) {
  std::vector<double> f(degree + 1);
  double c = std::exp(x0);
  for (int k = 0; k <= degree; ++k) {
    f[k] = c;
    c /= k + 1;
  }
  return f;
}
/// Taylor coefficients of sin(x) (cosine = false) or cos(x) (cosine = true) about x0: the k-th
/// derivative is sin or cos shifted by k quarter turns, over k!.
inline std::vector<double> sinusoid(double x0, bool cosine, int degree) {
  std::vector<double> f(degree + 1);
  const double derivatives[4] = {std::sin(x0), std::cos(x0), -std::sin(x0), -std::cos(x0)};
  double factorial = 1.0;
  for (int k = 0; k <= degree; ++k) {
    if (k > 0) factorial *= k;
    f[k] = derivatives[(k + (cosine ? 1 : 0)) % 4] / factorial;
  }
  return f;
}
}  // namespace series

/// 1 / p; p's constant term must be non-zero.
template <class S, int N>
TruncPoly<S, N> reciprocal(const TruncPoly<S, N>& p) {
  const double p0 = static_cast<double>(p.constant_term());
  if (p0 == 0.0) throw Error("reciprocal of a polynomial whose constant term is zero");
  return compose_series(p, series::reciprocal(p0, std::max(p.degree(), 0)));
}

/// sqrt(p); p's constant term must be positive.
template <class S, int N>
TruncPoly<S, N> sqrt(const TruncPoly<S, N>& p) {
  const double p0 = static_cast<double>(p.constant_term());
  if (!(p0 > 0.0)) throw Error("square root of a polynomial whose constant term is not positive");
  return compose_series(p, series::power(p0, 0.5, std::max(p.degree(), 0)));
}

/// p^a for real a; p's constant term must be positive.
template <class S, int N>
TruncPoly<S, N> pow(const TruncPoly<S, N>& p, double a) {
  const double p0 = static_cast<double>(p.constant_term());
  if (!(p0 > 0.0)) throw Error("real power of a polynomial whose constant term is not positive");
  return compose_series(p, series::power(p0, a, std::max(p.degree(), 0)));
}

/// exp(p), for any constant term.
template <class S, int N>
TruncPoly<S, N> exp(const TruncPoly<S, N>& p) {
  return compose_series(p, series::exponential(static_cast<double>(p.constant_term()), std::max(p.degree(), 0)));
}

/// sin(p) and cos(p), for any constant term.
template <class S, int N>
TruncPoly<S, N> sin(const TruncPoly<S, N>& p) {
  return compose_series(p, series::sinusoid(static_cast<double>(p.constant_term()), false, std::max(p.degree(), 0)));
}
template <class S, int N>
TruncPoly<S, N> cos(const TruncPoly<S, N>& p) {
  return compose_series(p, series::sinusoid(static_cast<double>(p.constant_term()), true, std::max(p.degree(), 0)));
}

template <class S, int N>
TruncPoly<S, N> operator/(const TruncPoly<S, N>& a, const TruncPoly<S, N>& b) {
  return a * reciprocal(b);
}
template <class S, int N>
TruncPoly<S, N> operator/(double s, const TruncPoly<S, N>& b) {
  return reciprocal(b) * s;
}
template <class S, int N>
TruncPoly<S, N> operator/(float s, const TruncPoly<S, N>& b) {
  return reciprocal(b) * s;
}
template <class S, int N>
TruncPoly<S, N> operator/(int s, const TruncPoly<S, N>& b) {
  return reciprocal(b) * s;
}

// --- Helpers that let one formula serve double and polynomials -------------------------------

/// The value of x about which a polynomial is expanded (the number itself for scalars).
inline double constant_part(double x) { return x; }
inline double constant_part(float x) { return x; }
template <class S, int N>
double constant_part(const TruncPoly<S, N>& p) {
  return static_cast<double>(p.constant_term());
}

}  // namespace polyopt
