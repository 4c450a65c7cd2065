// Optical materials: the medium between two surfaces and its refractive index n(lambda).
//
// Formulas (lambda in nanometres at the interface, L = lambda / 1000 in micrometres inside):
//   constant      n = c[0]
//   sellmeier     n^2 = 1 + c[0] + sum_i c[2i-1] L^2 / (L^2 - c[2i])
//   power_series  n^2 = c[0] + sum_i c[2i-1] L^c[2i]            (integer exponents c[2i])
//   cauchy        n = c[0] + c[1] / L^2                          (the {nd, vd} model, see docs)
//   herzberger    n = c0 + c1 M + c2 M^2 + c3 L^2 + c4 L^4 + c5 L^6, M = 1 / (L^2 - 0.028)
//   conrady       n = c0 + c1 / L + c2 / L^3.5
//   resonance2    n^2 = c0 + c1 / (L^2 - c2) + c3 L^2 / (L^2 - c4) + c5 L^2
//                 (AGF's Handbook of Optics 1 and 2 and Sellmeier 2; AGF's other formulas are
//                 sellmeier or power_series, see optics/agf_catalog.h)
// The catalogue figures come from the refractiveindex.info database (CC0), see README.
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "poly/series.h"

namespace polyopt {

enum class DispersionFormula {
  constant = 0,
  sellmeier = 1,
  power_series = 2,
  cauchy = 3,
  herzberger = 4,
  conrady = 5,
  resonance2 = 6,
};

/// Fraunhofer lines used for nd and vd (nm).
constexpr double kLambdaD = 587.5618;
constexpr double kLambdaF = 486.1327;
constexpr double kLambdaC = 656.2725;

class OpticalMaterial {
 public:
  /// Air, index exactly 1.
  OpticalMaterial();
  /// A catalogue glass (or "air"): case- and blank-insensitive, optional "MAKER:" prefix.
  /// Throws Error with a "did you mean" list when the name is unknown.
  explicit OpticalMaterial(const std::string& name);

  static OpticalMaterial constant(double n);
  /// A glass known only by nd and vd: the two-term Cauchy model n = A + B / L^2 through
  /// n(d) = nd with n(F) - n(C) = (nd - 1) / vd.
  static OpticalMaterial from_abbe(double nd, double vd);

  /// Refractive index at `lambda_nm`.
  double get_index(double lambda_nm) const { return index(lambda_nm); }

  /// The same formula for any number type (double, or a truncated polynomial in which the
  /// wavelength is a variable, so that dispersion enters the polynomial system exactly).
  template <class T>
  T index(const T& lambda_nm) const;

  const std::string& name() const { return name_; }
  const std::string& maker() const { return maker_; }
  DispersionFormula formula() const { return formula_; }
  const std::vector<double>& coefficients() const { return coefficients_; }
  bool is_air() const { return formula_ == DispersionFormula::constant && coefficients_[0] == 1.0; }
  /// Wavelength range (nm) over which the formula is valid; [0, inf) for constant and cauchy.
  double min_lambda_nm() const { return min_lambda_nm_; }
  double max_lambda_nm() const { return max_lambda_nm_; }
  bool in_range(double lambda_nm) const { return lambda_nm >= min_lambda_nm_ && lambda_nm <= max_lambda_nm_; }
  /// Catalogue nd and vd (computed from the formula for non-catalogue materials).
  double nd() const { return get_index(kLambdaD); }
  double vd() const { return (nd() - 1.0) / (get_index(kLambdaF) - get_index(kLambdaC)); }

  /// Whether the catalogue gives this material an absorption (an extinction table); without one
  /// it is taken as transparent (alpha = 0).
  bool absorbs() const { return !extinction_.empty(); }
  /// The extinction table: (lambda in micrometres, k), ascending in lambda; empty = transparent.
  const std::vector<std::pair<double, double>>& extinction() const { return extinction_; }

  /// Absorption coefficient alpha(lambda) = 4 pi k(lambda) / lambda, in 1/mm (lambda in mm), so
  /// that light loses the fraction 1 - exp(-alpha l) of its power over a path of l mm (Beer-
  /// Lambert). k is linear in lambda between the table's wavelengths and constant beyond its
  /// ends; 0 without a table. For any number type: the table segment is the one holding the value
  /// T is expanded about, so a polynomial in lambda gets that segment's linear k exactly.
  template <class T>
  T absorption_coefficient(const T& lambda_nm) const;

  /// Internal transmittance exp(-alpha(lambda) path) over `path_mm` of glass at `lambda_nm`
  /// (1 for materials without an extinction table).
  double internal_transmittance(double lambda_nm, double path_mm) const;

  /// A glass of a user catalogue (an AGF file): formula, coefficients (micrometres), range.
  static OpticalMaterial catalogue_glass(std::string maker, std::string name, DispersionFormula formula,
                                         std::vector<double> coefficients, double min_lambda_nm, double max_lambda_nm,
                                         std::vector<std::pair<double, double>> extinction);
  /// Adds the glasses of a user catalogue: name lookups find them before the built-in catalogue
  /// (a later catalogue before an earlier one), by plain name or "MAKER:NAME". Process-wide.
  static void add_catalogue(const std::vector<OpticalMaterial>& glasses);
  /// Forgets the user catalogues (for tests).
  static void clear_user_catalogues();

  /// "MAKER:NAME" for every catalogue glass, in catalogue order.
  static std::vector<std::string> catalogue_names();
  /// All catalogue glasses.
  static std::vector<OpticalMaterial> catalogue();

 private:
  std::string name_ = "air";
  std::string maker_;
  DispersionFormula formula_ = DispersionFormula::constant;
  std::vector<double> coefficients_{1.0};
  double min_lambda_nm_ = 0.0;
  double max_lambda_nm_ = INFINITY;
  std::vector<std::pair<double, double>> extinction_;  // (lambda_um, k)

  friend struct CatalogueLoader;
};

template <class T>
T OpticalMaterial::absorption_coefficient(const T& lambda_nm) const {
  constexpr double kPi = 3.14159265358979323846;
  if (extinction_.empty()) return lambda_nm * 0.0;
  // The segment [lower, upper] of the table about the expansion point; clamped at the ends.
  const double lambda0_um = constant_part(lambda_nm) * 1e-3;
  std::size_t upper = 0;
  while (upper < extinction_.size() && extinction_[upper].first <= lambda0_um) ++upper;
  T k = lambda_nm * 0.0;
  if (upper == 0) {
    k = k + extinction_.front().second;
  } else if (upper == extinction_.size()) {
    k = k + extinction_.back().second;
  } else {
    const auto& [l0, k0] = extinction_[upper - 1];
    const auto& [l1, k1] = extinction_[upper];
    k = k0 + (lambda_nm * 1e-3 - l0) * ((k1 - k0) / (l1 - l0));
  }
  // lambda in mm: lambda_nm * 1e-6.
  return k * (4.0 * kPi) / (lambda_nm * 1e-6);
}

namespace detail {
template <class T>
T integer_power(const T& base, int exponent) {
  if (exponent < 0) return 1.0 / integer_power(base, -exponent);
  T result = base * 0.0 + 1.0;
  for (int i = 0; i < exponent; ++i) result = result * base;
  return result;
}
}  // namespace detail

template <class T>
T OpticalMaterial::index(const T& lambda_nm) const {
  using std::sqrt;
  const auto& c = coefficients_;
  switch (formula_) {
    case DispersionFormula::constant: return lambda_nm * 0.0 + c[0];
    case DispersionFormula::cauchy: {
      const T L = lambda_nm * 1e-3;
      return c[0] + c[1] / (L * L);
    }
    case DispersionFormula::sellmeier: {
      const T L2 = (lambda_nm * 1e-3) * (lambda_nm * 1e-3);
      T n2 = L2 * 0.0 + (1.0 + c[0]);
      for (std::size_t i = 1; i + 1 < c.size(); i += 2) n2 = n2 + c[i] * L2 / (L2 - c[i + 1]);
      return sqrt(n2);
    }
    case DispersionFormula::herzberger: {
      const T L = lambda_nm * 1e-3;
      const T L2 = L * L;
      const T M = 1.0 / (L2 - 0.028);
      return c[0] + c[1] * M + c[2] * M * M + c[3] * L2 + c[4] * L2 * L2 + c[5] * L2 * L2 * L2;
    }
    case DispersionFormula::conrady: {
      const T L = lambda_nm * 1e-3;
      return c[0] + c[1] / L + c[2] / (L * L * L * sqrt(L));
    }
    case DispersionFormula::resonance2: {
      const T L = lambda_nm * 1e-3;
      const T L2 = L * L;
      return sqrt(c[0] + c[1] / (L2 - c[2]) + c[3] * L2 / (L2 - c[4]) + c[5] * L2);
    }
    case DispersionFormula::power_series: {
      const T L = lambda_nm * 1e-3;
      T n2 = L * 0.0 + c[0];
      for (std::size_t i = 1; i + 1 < c.size(); i += 2)
        n2 = n2 + c[i] * detail::integer_power(L, static_cast<int>(std::lround(c[i + 1])));
      return sqrt(n2);
    }
  }
  return lambda_nm * 0.0 + 1.0;
}

}  // namespace polyopt
