// AGF glass catalogues (src/optics/agf_catalog.h): every dispersion formula against index values
// computed here from the shared catalogue's data for the same glass (../shared/data/
// glass-catalog.json, refractiveindex.info) or from the formula as the Zemax manual writes it,
// the lookup order, internal transmittance, and the errors with their lines.
#include "optics/agf_catalog.h"

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "base/atomic_file.h"
#include "base/error.h"

namespace {

using namespace polyopt;

std::string agf_glass(const std::string& name, int formula, double nd, const std::vector<double>& cd,
                      double min_um = 0.3, double max_um = 2.5) {
  std::string text = fmt::format("NM {} {} 0 {:.6f} 50.0 0 0\nGC \nED 7.1 8.2 2.5 -0.0009 0\nCD", name, formula, nd);
  for (double c : cd) text += fmt::format(" {:.12g}", c);
  text += fmt::format("\nTD 0 0 0 0 0 0 20\nOD -1 -1 -1 -1 -1 -1\nLD {} {}\n", min_um, max_um);
  return text;
}

/// The index of a glass of the shared catalogue, from its record as the catalogue defines it.
double shared_index(const nlohmann::json& g, double lambda_um) {
  const auto c = g.at("coefficients").get<std::vector<double>>();
  const double L2 = lambda_um * lambda_um;
  double n2 = 0;
  if (g.at("formula") == "sellmeier") {
    n2 = 1 + c[0];
    for (std::size_t i = 1; i + 1 < c.size(); i += 2) n2 += c[i] * L2 / (L2 - c[i + 1]);
  } else {
    n2 = c[0];
    for (std::size_t i = 1; i + 1 < c.size(); i += 2) n2 += c[i] * std::pow(lambda_um, c[i + 1]);
  }
  return std::sqrt(n2);
}

const nlohmann::json* shared_glass(const nlohmann::json& cat, const std::string& maker, const std::string& name) {
  for (const auto& g : cat.at("glasses"))
    if (g.at("catalog") == maker && g.at("name") == name) return &g;
  return nullptr;
}

const double kWavelengthsUm[] = {0.4, 0.48613, 0.5875618, 0.65627, 0.8, 1.0};

}  // namespace

TEST_CASE("AGF: the Sellmeier and power-series formulas against the shared catalogue", "[agf]") {
  const std::string path = std::string(POLYOPT_SOURCE_DIR) + "/../shared/data/glass-catalog.json";
  if (!std::filesystem::exists(path)) {
    WARN("../shared/data/glass-catalog.json is not beside the repository");
    return;
  }
  const auto cat = nlohmann::json::parse(read_file(path));
  // A three-term Sellmeier glass: formulas 2 (Sellmeier 1), 6 (Sellmeier 3, a zero fourth term)
  // and 11 (Sellmeier 5, two zero terms).
  const nlohmann::json* bk7 = shared_glass(cat, "SCHOTT", "N-BK7");
  REQUIRE(bk7);
  const auto s = (*bk7)["coefficients"].get<std::vector<double>>();  // 0, K1, L1, K2, L2, K3, L3
  const std::vector<double> k3(s.begin() + 1, s.end());
  std::vector<double> k4 = k3, k5 = k3;
  k4.insert(k4.end(), {0, 0});
  k5.insert(k5.end(), {0, 0, 0, 0});
  // A power-series glass with the Schott formula's exponents (2, -2, -4, -6, -8): formulas 1
  // (Schott), 10 (Extended), 12 (Extended 2) with zero extra terms, 13 (Extended 3) reordered.
  const nlohmann::json* apl1 = shared_glass(cat, "OHARA", "APL1");
  REQUIRE(apl1);
  const auto p = (*apl1)["coefficients"].get<std::vector<double>>();
  const std::vector<double> schott = {p[0], p[1], p[3], p[5], p[7], p[9]};
  std::vector<double> extended = schott, extended2 = schott;
  extended.insert(extended.end(), {0, 0});
  extended2.insert(extended2.end(), {0, 0});
  const std::vector<double> extended3 = {p[0], p[1], 0, p[3], p[5], p[7], p[9], 0, 0};
  struct Case {
    int formula;
    const nlohmann::json* glass;
    std::vector<double> cd;
  };
  for (const Case& c : {Case{2, bk7, k3}, Case{6, bk7, k4}, Case{11, bk7, k5}, Case{1, apl1, schott},
                        Case{10, apl1, extended}, Case{12, apl1, extended2}, Case{13, apl1, extended3}}) {
    INFO("formula " << c.formula);
    const double nd = (*c.glass)["nd"].get<double>();
    const auto glasses = parse_agf(agf_glass("G", c.formula, nd, c.cd), "TEST", "t.agf");
    REQUIRE(glasses.size() == 1);
    for (double L : kWavelengthsUm) {
      INFO("lambda " << L << " um");
      CHECK(glasses[0].get_index(L * 1e3) == Approx(shared_index(*c.glass, L)).epsilon(1e-12));
    }
    CHECK(glasses[0].nd() == Approx(nd).epsilon(2e-6));
  }
}

TEST_CASE("AGF: Herzberger, Sellmeier 2 and 4, Conrady, Handbook 1 and 2 as the manual defines them", "[agf]") {
  struct Case {
    int formula;
    std::vector<double> cd;
    double (*n)(const std::vector<double>&, double);
  };
  const Case cases[] = {
      {3,
       {1.5, 0.004, 0.0001, -0.003, 1e-5, -1e-7},
       [](const std::vector<double>& c, double L) {
         const double M = 1 / (L * L - 0.028);
         return c[0] + c[1] * M + c[2] * M * M + c[3] * L * L + c[4] * std::pow(L, 4) + c[5] * std::pow(L, 6);
       }},
      {4,
       {0.1, 1.1, 0.08, 0.01, 0.3},
       [](const std::vector<double>& c, double L) {
         const double L2 = L * L;
         return std::sqrt(1 + c[0] + c[1] * L2 / (L2 - c[2] * c[2]) + c[3] / (L2 - c[4] * c[4]));
       }},
      {5,
       {1.49, 0.006, 0.0002},
       [](const std::vector<double>& c, double L) { return c[0] + c[1] / L + c[2] / std::pow(L, 3.5); }},
      {7,
       {2.27, 0.011, 0.012, 0.01},
       [](const std::vector<double>& c, double L) { return std::sqrt(c[0] + c[1] / (L * L - c[2]) - c[3] * L * L); }},
      {8,
       {1.3, 0.97, 0.01, 0.01},
       [](const std::vector<double>& c, double L) {
         return std::sqrt(c[0] + c[1] * L * L / (L * L - c[2]) - c[3] * L * L);
       }},
      {9,
       {1.2, 1.05, 0.007, 0.9, 100},
       [](const std::vector<double>& c, double L) {
         const double L2 = L * L;
         return std::sqrt(c[0] + c[1] * L2 / (L2 - c[2]) + c[3] * L2 / (L2 - c[4]));
       }},
  };
  for (const Case& c : cases) {
    INFO("formula " << c.formula);
    const double nd = c.n(c.cd, 0.5875618);
    const auto glasses = parse_agf(agf_glass("G", c.formula, nd, c.cd), "TEST", "t.agf");
    for (double L : kWavelengthsUm) {
      INFO("lambda " << L << " um");
      CHECK(glasses[0].get_index(L * 1e3) == Approx(c.n(c.cd, L)).epsilon(1e-12));
    }
  }
}

TEST_CASE("AGF: user glasses are found first, by name or MAKER:NAME; IT records give the transmittance", "[agf]") {
  // A catalogue that redefines N-BK7 (index 1.6, no dispersion to speak of) and adds a glass.
  const std::string text = agf_glass("N-BK7", 1, 1.6, {2.56, 0, 0, 0, 0, 0}) +
                           agf_glass("MYGLASS", 1, 1.7, {2.89, 0, 0, 0, 0, 0}) + "IT 0.5 0.9 10\nIT 0.4 0.5 10\n";
  const std::string dir = std::filesystem::temp_directory_path().string();
  const std::string path = dir + "/mycat.agf";
  write_file_atomically(path, text);
  OpticalMaterial::clear_user_catalogues();
  load_glass_catalog(path);
  CHECK(OpticalMaterial("N-BK7").get_index(550) == Approx(1.6));
  CHECK(OpticalMaterial("MYCAT:N-BK7").maker() == "MYCAT");
  CHECK(OpticalMaterial("SCHOTT:N-BK7").get_index(587.5618) == Approx(1.5168).margin(1e-4));
  const OpticalMaterial mine("myglass");
  CHECK(mine.get_index(550) == Approx(1.7));
  CHECK(mine.internal_transmittance(500, 10) == Approx(0.9));
  CHECK(mine.internal_transmittance(400, 10) == Approx(0.5));
  CHECK(mine.internal_transmittance(500, 20) == Approx(0.81));
  OpticalMaterial::clear_user_catalogues();
  CHECK_THROWS(OpticalMaterial("MYGLASS"));
  CHECK(OpticalMaterial("N-BK7").get_index(587.5618) == Approx(1.5168).margin(1e-4));
  std::filesystem::remove(path);
}

TEST_CASE("AGF: find_agf_file matches NAME.agf in any case, and only regular files", "[agf]") {
  char name[] = "/tmp/polyopt_agf_XXXXXX";
  REQUIRE(::mkdtemp(name) != nullptr);
  const std::filesystem::path dir = name;
  write_file_atomically((dir / "Schott.AGF").string(), agf_glass("G1", 1, 1.6, {2.56, 0, 0, 0, 0, 0}));
  std::filesystem::create_directories(dir / "ohara.agf");  // a directory, not a catalogue
  CHECK(find_agf_file(dir.string(), "SCHOTT") == (dir / "Schott.AGF").string());
  CHECK(find_agf_file(dir.string(), "schott") == (dir / "Schott.AGF").string());
  CHECK(find_agf_file(dir.string(), "OHARA").empty());
  CHECK(find_agf_file(dir.string(), "HOYA").empty());
  CHECK(find_agf_file((dir / "missing").string(), "SCHOTT").empty());
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);
}

TEST_CASE("AGF: malformed catalogues are refused with the line", "[agf]") {
  auto error_of = [](const std::string& text) {
    try {
      (void)parse_agf(text, "TEST", "t.agf");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(error_of("CD 1 2 3\n") == "t.agf:1: CD record before the first glass (NM)");
  CHECK(error_of("NM G 14 0 1.5 60 0 0\nCD 1 2 3\n") ==
        "t.agf:1: glass G: dispersion formula 14 is not an AGF formula (1 to 13)");
  CHECK(error_of("NM G 1 0 1.5 60 0 0\nLD 0.3 2.5\n") == "t.agf:1: glass G has no CD record (dispersion coefficients)");
  CHECK(error_of("NM G 1 0 1.5 60 0 0\nCD 2.56 0 0 0 0 0\nLD 0.3 2.5\n") ==
        "t.agf:1: glass G: the CD coefficients give nd = 1.600000, but the NM record says 1.5");
  CHECK(error_of("NM G 1 0 1.6 60 0 0\nCD 2.56 x 0 0 0 0\n") == "t.agf:2: CD: 'x' is not a number");
  CHECK(error_of("CC only a comment\n") == "t.agf: no glasses (NM records) in the catalogue");
}
