#include "optics/material.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/error.h"

namespace polyopt {
std::string_view embedded_glass_catalog();
}

using polyopt::Error;
using polyopt::kLambdaC;
using polyopt::kLambdaD;
using polyopt::kLambdaF;
using polyopt::OpticalMaterial;

namespace {

const double kPi = std::acos(-1.0);

std::string error_text(const std::string& glass) {
  try {
    OpticalMaterial m(glass);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

template <class F>
std::string error_text_of(F&& make) {
  try {
    make();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

/// A forward-mode dual number a + b eps (eps^2 = 0), to check index<T> on a type other than double.
struct Dual {
  double v = 0.0, d = 0.0;
};
Dual operator+(Dual a, Dual b) { return {a.v + b.v, a.d + b.d}; }
Dual operator-(Dual a, Dual b) { return {a.v - b.v, a.d - b.d}; }
Dual operator*(Dual a, Dual b) { return {a.v * b.v, a.d * b.v + a.v * b.d}; }
Dual operator/(Dual a, Dual b) { return {a.v / b.v, (a.d * b.v - a.v * b.d) / (b.v * b.v)}; }
Dual operator+(Dual a, double b) { return a + Dual{b, 0.0}; }
Dual operator+(double a, Dual b) { return Dual{a, 0.0} + b; }
Dual operator-(Dual a, double b) { return a - Dual{b, 0.0}; }
Dual operator*(Dual a, double b) { return a * Dual{b, 0.0}; }
Dual operator*(double a, Dual b) { return Dual{a, 0.0} * b; }
Dual operator/(double a, Dual b) { return Dual{a, 0.0} / b; }
Dual sqrt(Dual a) { return {std::sqrt(a.v), a.d / (2.0 * std::sqrt(a.v))}; }

}  // namespace

TEST_CASE("N-BK7 matches SCHOTT's published figures", "[material]") {
  const OpticalMaterial bk7("N-BK7");
  CHECK(bk7.name() == "N-BK7");
  CHECK(bk7.maker() == "SCHOTT");
  CHECK(bk7.formula() == polyopt::DispersionFormula::sellmeier);
  // SCHOTT data sheet N-BK7: nd 1.51680, vd 64.17, nF 1.52238, nC 1.51432, ne (546.0740 nm) 1.51872.
  CHECK(bk7.nd() == Approx(1.5168).margin(1e-4));
  CHECK(bk7.vd() == Approx(64.17).margin(0.05));
  CHECK(bk7.get_index(kLambdaF) == Approx(1.52238).margin(1e-5));
  CHECK(bk7.get_index(kLambdaC) == Approx(1.51432).margin(1e-5));
  CHECK(bk7.get_index(546.074) == Approx(1.51872).margin(1e-5));

  // The same Sellmeier formula evaluated here from SCHOTT's coefficients (C in um^2).
  const double B[3] = {1.03961212, 0.231792344, 1.01046945};
  const double C[3] = {0.00600069867, 0.0200179144, 103.560653};
  for (const double lambda_nm : {350.0, kLambdaF, kLambdaD, kLambdaC, 1000.0, 2000.0}) {
    const double L2 = lambda_nm * lambda_nm * 1e-6;
    double n2 = 1.0;
    for (int i = 0; i < 3; ++i) n2 += B[i] * L2 / (L2 - C[i]);
    INFO("lambda " << lambda_nm << " nm");
    CHECK(bk7.get_index(lambda_nm) == Approx(std::sqrt(n2)).epsilon(1e-14));
  }

  // Normal dispersion in the visible.
  CHECK(bk7.get_index(kLambdaF) > bk7.get_index(kLambdaD));
  CHECK(bk7.get_index(kLambdaD) > bk7.get_index(kLambdaC));

  CHECK(bk7.min_lambda_nm() == Approx(300.0));
  CHECK(bk7.max_lambda_nm() == Approx(2500.0));
  CHECK(bk7.in_range(kLambdaD));
  CHECK_FALSE(bk7.in_range(250.0));
  CHECK_FALSE(bk7.in_range(2600.0));
}

TEST_CASE("every catalogue glass reproduces its stored nd and vd", "[material]") {
  const auto json = nlohmann::json::parse(polyopt::embedded_glass_catalog());
  const auto& records = json.at("glasses");
  const auto glasses = OpticalMaterial::catalogue();
  const auto names = OpticalMaterial::catalogue_names();
  REQUIRE(glasses.size() == 1609);
  REQUIRE(records.size() == glasses.size());
  REQUIRE(names.size() == glasses.size());

  std::set<std::string> makers;
  for (std::size_t i = 0; i < glasses.size(); ++i) {
    const auto& g = glasses[i];
    const auto& r = records[i];
    INFO(names[i] << ": stored nd " << r.at("nd").get<double>() << ", vd " << r.at("vd").get<double>()
                  << "; formula nd " << g.nd() << ", vd " << g.vd());
    CHECK(names[i] == g.maker() + ":" + g.name());
    CHECK(g.name() == r.at("n").get<std::string>());
    makers.insert(g.maker());
    // The stored figures are the formula's, rounded to 6 and 3 decimals.
    CHECK(std::abs(g.nd() - r.at("nd").get<double>()) <= 5.1e-7);
    CHECK(std::abs(g.vd() - r.at("vd").get<double>()) <= 5.1e-4);
    CHECK(g.in_range(kLambdaF));
    CHECK(g.in_range(kLambdaC));
    CHECK(g.nd() > 1.0);
    CHECK(g.vd() > 0.0);
  }
  CHECK(makers == std::set<std::string>{"SCHOTT", "OHARA", "HOYA", "CDGM", "HIKARI", "SUMITA"});
  CHECK(std::set<std::string>(names.begin(), names.end()).size() == names.size());
}

TEST_CASE("every qualified catalogue name looks up its own glass", "[material]") {
  const auto glasses = OpticalMaterial::catalogue();
  const auto names = OpticalMaterial::catalogue_names();
  for (std::size_t i = 0; i < names.size(); ++i) {
    const OpticalMaterial m(names[i]);
    INFO(names[i]);
    REQUIRE(m.maker() == glasses[i].maker());
    REQUIRE(m.name() == glasses[i].name());
    REQUIRE(m.coefficients() == glasses[i].coefficients());
  }
}

TEST_CASE("from_abbe reproduces nd and vd with the Cauchy model", "[material]") {
  for (const auto& [nd, vd] : std::vector<std::pair<double, double>>{
           {1.5168, 64.17}, {1.0, 50.0}, {1.45846, 67.82}, {1.92286, 18.90}, {2.1, 16.0}}) {
    const auto m = OpticalMaterial::from_abbe(nd, vd);
    INFO("nd " << nd << " vd " << vd << ": got nd " << m.nd() << " vd " << m.vd());
    CHECK(m.formula() == polyopt::DispersionFormula::cauchy);
    CHECK(m.nd() == Approx(nd).epsilon(1e-14));
    CHECK(m.get_index(kLambdaF) - m.get_index(kLambdaC) == Approx((nd - 1.0) / vd).epsilon(1e-12));
    if (nd > 1.0) CHECK(m.vd() == Approx(vd).epsilon(1e-12));
    CHECK(m.maker().empty());
    CHECK(m.min_lambda_nm() == 0.0);
    CHECK(std::isinf(m.max_lambda_nm()));
    CHECK_FALSE(m.is_air());
  }
  const auto m = OpticalMaterial::from_abbe(1.5168, 64.17);
  CHECK(m.name() == "nd=1.5168,vd=64.17");
  // n = A + B / L^2 exactly.
  const double A = m.coefficients()[0], B = m.coefficients()[1];
  CHECK(m.get_index(700.0) == Approx(A + B / 0.49).epsilon(1e-15));
  CHECK(B > 0.0);
  // A glass of N-BK7's nd and vd is close to N-BK7 across the visible.
  const OpticalMaterial bk7("N-BK7");
  for (const double lambda_nm : {450.0, 550.0, 650.0})
    CHECK(std::abs(m.get_index(lambda_nm) - bk7.get_index(lambda_nm)) < 5e-4);

  CHECK(error_text_of([] { OpticalMaterial::from_abbe(0.9, 50.0); }) ==
        "glass nd = 0.9 is not a finite index of at least 1");
  CHECK(error_text_of([] { OpticalMaterial::from_abbe(1.5, 0.0); }) ==
        "glass vd = 0 is not a finite, positive Abbe number");
  CHECK(error_text_of([] { OpticalMaterial::from_abbe(1.5, -20.0); }) ==
        "glass vd = -20 is not a finite, positive Abbe number");
  CHECK(error_text_of([] { OpticalMaterial::from_abbe(NAN, 50.0); }) ==
        "glass nd = nan is not a finite index of at least 1");
  CHECK(error_text_of([] { OpticalMaterial::from_abbe(INFINITY, 50.0); }) ==
        "glass nd = inf is not a finite index of at least 1");
}

TEST_CASE("air has index exactly 1", "[material]") {
  const std::vector<OpticalMaterial> airs = {OpticalMaterial(), OpticalMaterial("air"), OpticalMaterial(" AIR "),
                                             OpticalMaterial("Air"), OpticalMaterial::constant(1.0)};
  for (const auto& air : airs) {
    CHECK(air.is_air());
    CHECK(air.name() == "air");
    CHECK(air.maker().empty());
    for (const double lambda_nm : {200.0, 400.0, kLambdaD, 1000.0, 2500.0, 10000.0}) {
      CHECK(air.get_index(lambda_nm) == 1.0);
      CHECK(air.index(lambda_nm) == 1.0);
    }
    CHECK(air.internal_transmittance(kLambdaD, 100.0) == 1.0);
    CHECK(air.in_range(1e6));
  }
}

TEST_CASE("constant materials", "[material]") {
  const auto m = OpticalMaterial::constant(1.6);
  CHECK(m.name() == "n=1.6");
  CHECK_FALSE(m.is_air());
  for (const double lambda_nm : {400.0, 700.0}) CHECK(m.get_index(lambda_nm) == 1.6);
  CHECK(error_text_of([] { OpticalMaterial::constant(0.99); }) ==
        "refractive index 0.99 is not a finite number of at least 1");
  CHECK(error_text_of([] { OpticalMaterial::constant(NAN); }) ==
        "refractive index nan is not a finite number of at least 1");
}

TEST_CASE("glass lookup ignores case, blanks and underscores", "[material]") {
  const OpticalMaterial reference("N-BK7");
  for (const char* spelling :
       {"n-bk7", "N-bk7", " N-BK7 ", "N - BK 7", "n-bk_7", "\tN-BK7\n", "schott:n-bk7", "Schott : N-BK7"}) {
    INFO(spelling);
    const OpticalMaterial m(spelling);
    CHECK(m.name() == "N-BK7");
    CHECK(m.maker() == "SCHOTT");
    CHECK(m.coefficients() == reference.coefficients());
  }
  // '-' is part of the name.
  CHECK(error_text("NBK7") == "unknown glass 'NBK7' (did you mean 'N-BK7', 'NBF1', 'N-K5'?)");
  // Names with lower-case letters and parentheses.
  CHECK(OpticalMaterial("k-lafk50(m)").name() == "K-LaFK50(M)");
  CHECK(OpticalMaterial("K-LaFK50").name() == "K-LaFK50");
  CHECK(OpticalMaterial("n-bk7hti").name() == "N-BK7HTi");
}

TEST_CASE("a maker prefix selects the maker; without one the preference order decides", "[material]") {
  const OpticalMaterial bsl7("OHARA:S-BSL7");
  CHECK(bsl7.maker() == "OHARA");
  CHECK(bsl7.name() == "S-BSL7");
  CHECK(bsl7.nd() == Approx(1.51633).margin(1e-5));
  CHECK(OpticalMaterial("S-BSL7").maker() == "OHARA");

  // F2 is in SCHOTT, CDGM and HIKARI; SCHOTT comes first in the preference order.
  const OpticalMaterial f2("F2"), schott("SCHOTT:F2"), cdgm("CDGM:F2"), hikari("hikari:f2");
  CHECK(f2.maker() == "SCHOTT");
  CHECK(schott.maker() == "SCHOTT");
  CHECK(cdgm.maker() == "CDGM");
  CHECK(hikari.maker() == "HIKARI");
  CHECK(f2.coefficients() == schott.coefficients());
  CHECK(cdgm.formula() == polyopt::DispersionFormula::power_series);
  CHECK(std::abs(schott.nd() - cdgm.nd()) > 1e-3);  // 1.62004 vs 1.61293
  CHECK(schott.coefficients() != hikari.coefficients());
  // HOYA lists E-F2 and BAF10; HIKARI has both, HOYA is preferred.
  CHECK(OpticalMaterial("E-F2").maker() == "HOYA");
  CHECK(OpticalMaterial("BAF10").maker() == "HOYA");
  CHECK(OpticalMaterial("HIKARI:BAF10").maker() == "HIKARI");
  // CDGM before HIKARI.
  CHECK(OpticalMaterial("F3").maker() == "CDGM");
}

TEST_CASE("unknown glasses are errors with a did-you-mean list", "[material]") {
  CHECK(error_text("N-BK8") == "unknown glass 'N-BK8' (did you mean 'N-BK7', 'N-BK10', 'N-BAK1'?)");
  CHECK(error_text("sf-11") == "unknown glass 'sf-11' (did you mean 'SF11', 'SF1', 'SF10'?)");
  CHECK(error_text("unobtainium") == "unknown glass 'unobtainium'");
  CHECK(error_text("") == "empty glass name");
  CHECK(error_text("  ") == "empty glass name");
  CHECK(error_text("HOYA:F2") == "unknown glass 'HOYA:F2' (did you mean 'SCHOTT:F2', 'CDGM:F2', 'HIKARI:F2'?)");
  CHECK(error_text("OHARA:N-BK7") == "unknown glass 'OHARA:N-BK7' (did you mean 'SCHOTT:N-BK7'?)");
  CHECK(error_text("OHARA:S-BSL8") ==
        "unknown glass 'OHARA:S-BSL8' (did you mean 'OHARA:S-BSL7', 'OHARA:S-BSM18', 'OHARA:S-BSM2'?)");
  CHECK(error_text("OHRA:S-BSL7") == "unknown glass maker 'OHRA' in 'OHRA:S-BSL7' (did you mean 'OHARA'?)");
  CHECK(error_text("SCHOTT:air") == "unknown glass 'SCHOTT:air'");
}

TEST_CASE("internal transmittance follows the extinction table", "[material]") {
  const OpticalMaterial bk7("N-BK7");
  // SCHOTT data sheet N-BK7, internal transmittance of 25 mm: 0.992 at 400 nm, 0.994 at 500 nm,
  // 0.996 at 700 nm (three decimals).
  CHECK(bk7.internal_transmittance(400.0, 25.0) == Approx(0.992).margin(6e-4));
  CHECK(bk7.internal_transmittance(500.0, 25.0) == Approx(0.994).margin(6e-4));
  CHECK(bk7.internal_transmittance(700.0, 25.0) == Approx(0.996).margin(6e-4));
  // At a table wavelength, exp(-4 pi k d / lambda) with k = 9.5781e-9 at 0.5 um.
  CHECK(bk7.internal_transmittance(500.0, 10.0) ==
        Approx(std::exp(-4.0 * kPi * 9.5781e-9 * 10.0 / 5e-4)).epsilon(1e-13));
  // Between entries k is linear in the wavelength: (0.5 um, 9.5781e-9) .. (0.546 um, 6.9658e-9).
  const double k_mid = 0.5 * (9.5781e-9 + 6.9658e-9);
  CHECK(bk7.internal_transmittance(523.0, 10.0) ==
        Approx(std::exp(-4.0 * kPi * k_mid * 10.0 / 5.23e-4)).epsilon(1e-13));
  // Beyond the table k is the end value (k = 2.8607e-6 at 0.3 um).
  CHECK(bk7.internal_transmittance(250.0, 1.0) ==
        Approx(std::exp(-4.0 * kPi * 2.8607e-6 * 1.0 / 2.5e-4)).epsilon(1e-13));

  // In (0, 1], 1 over no path, decreasing with path, multiplicative over paths, for every glass.
  for (const auto& g : OpticalMaterial::catalogue()) {
    for (const double lambda_nm : {g.min_lambda_nm(), 400.0, kLambdaD, 1000.0, g.max_lambda_nm()}) {
      INFO(g.maker() << ":" << g.name() << " at " << lambda_nm << " nm");
      const double t1 = g.internal_transmittance(lambda_nm, 1.0);
      const double t10 = g.internal_transmittance(lambda_nm, 10.0);
      CHECK(g.internal_transmittance(lambda_nm, 0.0) == 1.0);
      CHECK(t1 > 0.0);
      CHECK(t1 <= 1.0);
      CHECK(t10 <= t1);
      CHECK(t10 == Approx(std::pow(t1, 10.0)).epsilon(1e-12));
    }
  }
  CHECK(bk7.internal_transmittance(400.0, 50.0) < bk7.internal_transmittance(400.0, 5.0));
  // Strongly absorbing in the near UV: 25 mm at 310 nm is well below 1/2.
  CHECK(bk7.internal_transmittance(310.0, 25.0) < 0.5);

  // A glass with no extinction data (or all zero) transmits everything.
  const auto json = nlohmann::json::parse(polyopt::embedded_glass_catalog());
  std::size_t without_table = 0;
  for (const auto& r : json.at("glasses")) {
    if (r.contains("kg")) continue;
    ++without_table;
    const OpticalMaterial m(r.at("m").get<std::string>() + ":" + r.at("n").get<std::string>());
    CHECK(m.internal_transmittance(kLambdaD, 100.0) == 1.0);
  }
  CHECK(without_table > 0);
}

TEST_CASE("index<T> is get_index for double and differentiates correctly for a dual number", "[material]") {
  const std::vector<OpticalMaterial> materials = {OpticalMaterial("N-BK7"),
                                                  OpticalMaterial("CDGM:F2"),
                                                  OpticalMaterial("SUMITA:K-LaFK50(M)"),
                                                  OpticalMaterial::from_abbe(1.6, 40.0),
                                                  OpticalMaterial::constant(1.7),
                                                  OpticalMaterial()};
  for (const auto& m : materials) {
    for (const double lambda_nm : {420.0, kLambdaF, kLambdaD, kLambdaC, 900.0}) {
      INFO(m.name() << " at " << lambda_nm << " nm");
      CHECK(m.index<double>(lambda_nm) == m.get_index(lambda_nm));
      const Dual n = m.index(Dual{lambda_nm, 1.0});
      CHECK(n.v == Approx(m.get_index(lambda_nm)).epsilon(1e-15));
      // dn/dlambda against a central difference (O(h^2) error, h = 1e-3 nm).
      const double h = 1e-3;
      const double fd = (m.get_index(lambda_nm + h) - m.get_index(lambda_nm - h)) / (2.0 * h);
      CHECK(n.d == Approx(fd).epsilon(1e-6).margin(1e-12));
      if (m.formula() != polyopt::DispersionFormula::constant) CHECK(n.d < 0.0);
    }
  }
}

TEST_CASE("absorption coefficient: 4 pi k / lambda, k linear in lambda, for double and polynomials", "[material]") {
  // A glass whose table has three entries (lambda in um, k).
  const OpticalMaterial glass =
      OpticalMaterial::catalogue_glass("TEST", "ABSORBER", polyopt::DispersionFormula::constant, {1.5}, 300, 2000,
                                       {{0.45, 3e-6}, {0.55, 1.5e-6}, {0.65, 1e-6}});
  REQUIRE(glass.absorbs());
  const auto alpha_of = [](double k, double lambda_nm) { return 4 * kPi * k / (lambda_nm * 1e-6); };
  CHECK(glass.absorption_coefficient(550.0) == Approx(alpha_of(1.5e-6, 550)).epsilon(1e-14));
  CHECK(glass.absorption_coefficient(500.0) == Approx(alpha_of(2.25e-6, 500)).epsilon(1e-14));
  // Constant k beyond the table's ends.
  CHECK(glass.absorption_coefficient(400.0) == Approx(alpha_of(3e-6, 400)).epsilon(1e-14));
  CHECK(glass.absorption_coefficient(800.0) == Approx(alpha_of(1e-6, 800)).epsilon(1e-14));
  CHECK(glass.internal_transmittance(500.0, 20.0) == Approx(std::exp(-20 * alpha_of(2.25e-6, 500))).epsilon(1e-14));
  // As a polynomial in lambda about 500 nm: the value, and the derivative of 4 pi k(L) / L with
  // dk/dlambda = -1.5e-6 / 100 nm on that segment.
  using Poly = polyopt::TruncPoly<double, 1>;
  const Poly alpha = glass.absorption_coefficient(Poly::variable(0, 4, 500.0));
  CHECK(alpha.coefficient({0}) == Approx(glass.absorption_coefficient(500.0)).epsilon(1e-14));
  const double dk = -1.5e-6 / 100.0, k = 2.25e-6, L = 500e-6;
  const double derivative = 4 * kPi * (dk / L - k / (L * L) * 1e-6);
  CHECK(alpha.coefficient({1}) == Approx(derivative).epsilon(1e-12));
  // Materials without a table are transparent.
  CHECK_FALSE(OpticalMaterial::constant(1.6).absorbs());
  CHECK(OpticalMaterial::constant(1.6).absorption_coefficient(500.0) == 0.0);
  CHECK(OpticalMaterial("N-BK7").absorbs());
}
