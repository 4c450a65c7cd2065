// Thin-film coatings (optics/coating.h) against closed forms and an independent computation: the
// quarter-wave reflectance at normal incidence, the Airy summation of the multiple reflections in
// a single layer at oblique incidence (frustrated total reflection included), and R + T = 1.
#include "optics/coating.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <complex>

#include "poly/trunc_poly.h"

using namespace polyopt;

namespace {

using cplx = std::complex<double>;

/// Amplitude reflection coefficient of a bare interface a -> b for s or p light (cosines may be
/// complex: evanescent waves).
cplx fresnel_r(double na, double nb, cplx cos_a, cplx cos_b, bool p) {
  return p ? (nb * cos_a - na * cos_b) / (nb * cos_a + na * cos_b)
           : (na * cos_a - nb * cos_b) / (na * cos_a + nb * cos_b);
}

/// Single-layer reflectance by summing the multiply reflected waves (Airy):
/// r = (r01 + r12 e^{2 i beta}) / (1 + r01 r12 e^{2 i beta}), beta = 2 pi n1 d cos(theta1) / lambda.
double airy_reflectance(double n0, double n1, double n2, double d_nm, double lambda_nm, double sin0, bool p) {
  const cplx cos0 = std::sqrt(cplx(1 - sin0 * sin0));
  const cplx cos1 = std::sqrt(cplx(1 - std::pow(n0 * sin0 / n1, 2)));
  const cplx cos2 = std::sqrt(cplx(1 - std::pow(n0 * sin0 / n2, 2)));
  const cplx r01 = fresnel_r(n0, n1, cos0, cos1, p), r12 = fresnel_r(n1, n2, cos1, cos2, p);
  const cplx phase = std::exp(cplx(0, 2) * (2 * std::acos(-1.0) * n1 * d_nm / lambda_nm) * cos1);
  return std::norm((r01 + r12 * phase) / (1.0 + r01 * r12 * phase));
}

InterfacePower<double> coated(const Coating& c, double n1, double n2, double sin_i, double lambda) {
  const double cos_i = std::sqrt(1 - sin_i * sin_i);
  const double cos_t = std::sqrt(1 - std::pow(n1 * sin_i / n2, 2));
  return coated_interface(c, n1, n2, cos_i, cos_t, lambda);
}

Coating layers(std::initializer_list<ThinFilmLayer> l) { return Coating{std::vector<ThinFilmLayer>(l)}; }

}  // namespace

TEST_CASE("a quarter-wave layer at normal incidence reflects ((n0 ns - n1^2) / (n0 ns + n1^2))^2", "[coating]") {
  for (const double ns : {1.52, 1.7, 1.9})
    for (const double n1 : {1.38, 1.46, 2.1}) {
      const Coating c = layers({{n1, quarter_wave_thickness_nm(n1, 550)}});
      const InterfacePower<double> p = coated(c, 1.0, ns, 0.0, 550);
      const double expected = std::pow((ns - n1 * n1) / (ns + n1 * n1), 2);
      CAPTURE(ns, n1, p.reflectance);
      CHECK(p.reflectance == Approx(expected).margin(1e-14));
      CHECK(p.reflectance + p.transmittance == Approx(1.0).epsilon(1e-14));
    }
  // MgF2 on N-BK7-like glass: 1.3 % instead of the bare 4.3 %.
  const double bare = std::pow(0.52 / 2.52, 2);
  const double r =
      coated(layers({{kMgF2Index, quarter_wave_thickness_nm(kMgF2Index, 550)}}), 1.0, 1.52, 0, 550).reflectance;
  CHECK(r < bare / 3);
  // A half-wave layer is absent at its wavelength, and so is a layer of zero thickness.
  CHECK(coated(layers({{1.38, 2 * quarter_wave_thickness_nm(1.38, 550)}}), 1.0, 1.52, 0, 550).reflectance ==
        Approx(bare).epsilon(1e-12));
  CHECK(coated(layers({{1.8, 0.0}}), 1.0, 1.52, 0.3, 500).reflectance ==
        Approx(coated(Coating{}, 1.0, 1.52, 0.3, 500).reflectance).epsilon(1e-13));
}

TEST_CASE("an uncoated interface is the Fresnel formula", "[coating]") {
  const double n1 = 1.0, n2 = 1.6, sin_i = 0.5;
  const double cos_i = std::sqrt(1 - sin_i * sin_i), cos_t = std::sqrt(1 - std::pow(n1 * sin_i / n2, 2));
  const double rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
  const double rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
  const InterfacePower<double> p = coated(Coating{}, n1, n2, sin_i, 550);
  CHECK(p.transmittance == Approx(1 - 0.5 * (rs * rs + rp * rp)).epsilon(1e-14));
}

TEST_CASE("a single layer at oblique incidence agrees with the Airy summation, s and p", "[coating]") {
  struct Case {
    double n0, n1, n2, d_nm, lambda_nm, sin0;
  };
  const Case cases[] = {
      {1.0, 1.38, 1.52, 99.6, 550, 0.3},
      {1.0, 1.38, 1.52, 99.6, 450, 0.7},
      {1.0, 2.3, 1.6, 310, 633, 0.5},
      {1.7, 1.38, 1.0, 120, 550, 0.4},
      {1.52, 1.38, 1.0, 99.6, 500, 0.62},
      // Glass -> thin low-index layer -> glass beyond the layer's critical angle: the wave in the
      // layer is evanescent and tunnels (frustrated total reflection).
      {1.7, 1.38, 1.6, 80, 550, 0.85},
      {1.7, 1.0, 1.6, 300, 550, 0.9},
  };
  for (const Case& k : cases) {
    const Coating c = layers({{k.n1, k.d_nm}});
    const InterfacePower<double> p = coated(c, k.n0, k.n2, k.sin0, k.lambda_nm);
    const double rs = airy_reflectance(k.n0, k.n1, k.n2, k.d_nm, k.lambda_nm, k.sin0, false);
    const double rp = airy_reflectance(k.n0, k.n1, k.n2, k.d_nm, k.lambda_nm, k.sin0, true);
    CAPTURE(k.n0, k.n1, k.n2, k.d_nm, k.lambda_nm, k.sin0, rs, rp, p.reflectance);
    CHECK(p.reflectance == Approx(0.5 * (rs + rp)).margin(1e-13));
    CHECK(p.reflectance + p.transmittance == Approx(1.0).epsilon(1e-13));
  }
}

TEST_CASE("lossless stacks conserve energy, R + T = 1, at every angle", "[coating]") {
  const Coating stack = layers({{1.38, 95}, {2.05, 130}, {1.62, 80}, {1.38, 40}});
  for (const double sin_i : {0.0, 0.2, 0.5, 0.8, 0.95})
    for (const double lambda : {400.0, 550.0, 700.0})
      for (const auto& [n1, n2] : {std::pair{1.0, 1.52}, std::pair{1.75, 1.0}, std::pair{1.6, 1.62}}) {
        if (n1 * sin_i >= n2) continue;  // total internal reflection: blocked before
        const InterfacePower<double> p = coated(stack, n1, n2, sin_i, lambda);
        CAPTURE(sin_i, lambda, n1, n2, p.reflectance);
        CHECK(p.reflectance >= 0);
        CHECK(p.reflectance + p.transmittance == Approx(1.0).epsilon(1e-12));
      }
}

TEST_CASE("the coated transmittance as a polynomial in cos(theta) is its Taylor expansion", "[coating]") {
  // T(cos_i) about cos_i = 0.98, with cos_t following by Snell; evaluated up to 0.01 off, the
  // degree-8 polynomial agrees with the double formula to the truncation's order.
  using Poly = TruncPoly<double, 1>;
  const Coating stack = layers({{1.38, 99.6}, {2.05, 67}});
  const double n1 = 1.0, n2 = 1.6, lambda = 520;
  const Poly cos_i = 0.98 + Poly::variable(0, 8);
  const Poly cos_t = sqrt(1.0 - (n1 / n2) * (n1 / n2) * (1.0 - cos_i * cos_i));
  const Poly t = coated_interface(stack, Poly(n1), Poly(n2), cos_i, cos_t, Poly(lambda)).transmittance;
  for (const double h : {0.0, 0.005, 0.01}) {
    const double ci = 0.98 + h, ct = std::sqrt(1 - std::pow(n1 / n2, 2) * (1 - ci * ci));
    const double exact = coated_interface(stack, n1, n2, ci, ct, lambda).transmittance;
    double value = 0, power = 1;
    for (int k = 0; k <= 8; ++k, power *= h) value += t.coefficient({k}) * power;
    CAPTURE(h, exact, value);
    CHECK(value == Approx(exact).margin(1e-12));
  }
}
