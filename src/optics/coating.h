// Thin-film coatings on a surface: the reflectance and transmittance of a stack of lossless layers
// between two media, by the characteristic (transfer) matrix of each layer (Born & Wolf,
// Principles of Optics, 1.6; Macleod, Thin-Film Optical Filters, 2.2), for s and p light.
//
// For a layer of index n_j and thickness d_j, with cos(theta_j) from Snell's law
// (n_j sin(theta_j) = n1 sin(theta_1)), phase thickness delta_j = 2 pi n_j d_j cos(theta_j) / lambda
// and tilted admittance eta_j = n_j cos(theta_j) (s) or n_j / cos(theta_j) (p), the matrix is
//   M_j = [[cos delta_j, i sin delta_j / eta_j], [i eta_j sin delta_j, cos delta_j]].
// With M = M_1 M_2 ... (layers in the order the light meets them), [B, C] = M [1, eta_2] and
//   r = (eta_1 B - C) / (eta_1 B + C),  R = |r|^2,  T = 4 eta_1 eta_2 / |eta_1 B + C|^2.
// For lossless layers every M_j has the form [[a, i b], [i c, d]] with a, b, c, d real, even in a
// layer where the light is evanescent (cos(theta_j) imaginary: cos and sin become cosh and i sinh),
// and products keep that form; so the whole computation is in real numbers, written once for
// double and for truncated polynomials (the compiled transmittance composes it like the Fresnel
// term, about the axis ray, where no layer is evanescent).
#pragma once

#include <cmath>
#include <vector>

#include "poly/series.h"

namespace polyopt {

/// One layer of a coating: a non-dispersive index and a physical thickness.
struct ThinFilmLayer {
  double index = 1.38;      ///< refractive index (>= 1)
  double thickness_nm = 0;  ///< physical thickness, nm (>= 0)
};

/// A surface's coating: layers from the medium before the surface (in the prescription's order)
/// to the medium after it. No layers = uncoated (the plain Fresnel formula).
struct Coating {
  std::vector<ThinFilmLayer> layers;
  bool empty() const { return layers.empty(); }
};

/// Index of magnesium fluoride, the classic single-layer antireflection coating.
constexpr double kMgF2Index = 1.38;

/// The unpolarised power reflectance and transmittance of an interface (the means of s and p).
template <class T>
struct InterfacePower {
  T reflectance, transmittance;
};

namespace detail {

/// The characteristic matrix [[a, i b], [i c, d]] of a lossless stack, as its real parts.
template <class T>
struct FilmMatrix {
  T a, b, c, d;
};

/// s (p = false) or p power reflectance and transmittance of the stack between admittances eta1 and
/// eta2; cos_in = cos(theta) in the incident medium of index n1.
template <class T>
void stack_power(const Coating& coating, const T& n1, const T& cos_in, const T& lambda_nm, const T& eta1, const T& eta2,
                 bool p, T& reflectance, T& transmittance) {
  using std::cos;
  using std::exp;
  using std::sin;
  using std::sqrt;
  constexpr double kPi = 3.14159265358979323846;
  const T zero = eta1 * 0.0;
  FilmMatrix<T> m{zero + 1.0, zero, zero, zero + 1.0};
  const T sin2_in = 1.0 - cos_in * cos_in;
  for (const ThinFilmLayer& layer : coating.layers) {
    const double n = layer.index;
    T cos2 = 1.0 - (n1 / n) * (n1 / n) * sin2_in;
    // Exactly at the layer's critical angle both branches divide 0 by 0; a step off it is exact
    // to double precision.
    if (constant_part(cos2) == 0) cos2 = cos2 + 1e-300;
    T a, b, c;  // the layer's matrix is [[a, i b], [i c, a]]
    if (constant_part(cos2) > 0) {
      const T cos_j = sqrt(cos2);
      const T delta = (2.0 * kPi * n * layer.thickness_nm) * cos_j / lambda_nm;
      const T eta = p ? n / cos_j : n * cos_j;
      a = cos(delta);
      b = sin(delta) / eta;
      c = eta * sin(delta);
    } else {
      // Evanescent: cos(theta_j) = i kappa, delta = i beta, eta = i g (g = n kappa, or -n / kappa
      // for p); cos(delta) = cosh(beta), sin(delta) = i sinh(beta).
      const T kappa = sqrt(-cos2);
      const T beta = (2.0 * kPi * n * layer.thickness_nm) * kappa / lambda_nm;
      const T g = p ? -n / kappa : n * kappa;
      const T e = exp(beta), e_inv = exp(-beta);
      a = 0.5 * (e + e_inv);
      const T sinh = 0.5 * (e - e_inv);
      b = sinh / g;
      c = -(g * sinh);
    }
    // [[m.a, i m.b], [i m.c, m.d]] [[a, i b], [i c, a]]
    m = FilmMatrix<T>{m.a * a - m.b * c, m.a * b + m.b * a, m.c * a + m.d * c, m.d * a - m.c * b};
  }
  // B = a + i b eta2, C = i c + d eta2; eta1 B +- C.
  const T sum_re = eta1 * m.a + m.d * eta2, sum_im = eta1 * m.b * eta2 + m.c;
  const T diff_re = eta1 * m.a - m.d * eta2, diff_im = eta1 * m.b * eta2 - m.c;
  const T denominator = sum_re * sum_re + sum_im * sum_im;
  reflectance = (diff_re * diff_re + diff_im * diff_im) / denominator;
  transmittance = 4.0 * eta1 * eta2 / denominator;
}

}  // namespace detail

/// The unpolarised reflectance and transmittance (means of s and p) of a coated interface from the
/// medium of index n1 into that of n2, for a ray meeting it at cos_i = |d . N| and leaving at
/// cos_t (both real: total internal reflection is blocked before), at lambda_nm. With no layers
/// this is the Fresnel formula.
template <class T>
InterfacePower<T> coated_interface(const Coating& coating, const T& n1, const T& n2, const T& cos_i, const T& cos_t,
                                   const T& lambda_nm) {
  T rs, ts, rp, tp;
  detail::stack_power(coating, n1, cos_i, lambda_nm, n1 * cos_i, n2 * cos_t, false, rs, ts);
  detail::stack_power(coating, n1, cos_i, lambda_nm, n1 / cos_i, n2 / cos_t, true, rp, tp);
  return {0.5 * (rs + rp), 0.5 * (ts + tp)};
}

/// The physical thickness of a quarter-wave layer of index n at lambda0: lambda0 / (4 n), so that
/// its optical thickness n d is a quarter of the wavelength at normal incidence.
inline double quarter_wave_thickness_nm(double index, double lambda0_nm) { return lambda0_nm / (4.0 * index); }

}  // namespace polyopt
