#include "optics/agf_catalog.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <mutex>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/numbers.h"
#include "base/text_encoding.h"

namespace polyopt {
namespace {

/// n^2 = c0 + sum a_i L^e_i as power_series coefficients.
std::vector<double> power_terms(const std::vector<double>& cd, const std::vector<int>& exponents) {
  std::vector<double> c = {cd[0]};
  for (std::size_t i = 0; i < exponents.size(); ++i) {
    c.push_back(cd[i + 1]);
    c.push_back(exponents[i]);
  }
  return c;
}

/// Sellmeier terms K1 L1 K2 L2 ... with n^2 = 1 + offset + sum.
std::vector<double> sellmeier_terms(const std::vector<double>& cd, std::size_t terms, double offset) {
  std::vector<double> c = {offset};
  for (std::size_t i = 0; i < 2 * terms; ++i) c.push_back(cd[i]);
  return c;
}

struct Formula {
  DispersionFormula formula;
  std::vector<double> coefficients;
};

/// The AGF formula number `id` with the CD record's coefficients as one of OpticalMaterial's.
bool convert(int id, const std::vector<double>& cd, Formula& out) {
  switch (id) {
    case 1: out = {DispersionFormula::power_series, power_terms(cd, {2, -2, -4, -6, -8})}; return true;
    case 2: out = {DispersionFormula::sellmeier, sellmeier_terms(cd, 3, 0.0)}; return true;
    case 3: out = {DispersionFormula::herzberger, {cd[0], cd[1], cd[2], cd[3], cd[4], cd[5]}}; return true;
    case 4:  // n^2 - 1 = A + B1 L^2 / (L^2 - l1^2) + B2 / (L^2 - l2^2)
      out = {DispersionFormula::resonance2, {1.0 + cd[0], cd[3], cd[4] * cd[4], cd[1], cd[2] * cd[2], 0.0}};
      return true;
    case 5: out = {DispersionFormula::conrady, {cd[0], cd[1], cd[2]}}; return true;
    case 6: out = {DispersionFormula::sellmeier, sellmeier_terms(cd, 4, 0.0)}; return true;
    case 7: out = {DispersionFormula::resonance2, {cd[0], cd[1], cd[2], 0.0, 0.0, -cd[3]}}; return true;
    case 8: out = {DispersionFormula::resonance2, {cd[0], 0.0, 0.0, cd[1], cd[2], -cd[3]}}; return true;
    case 9: out = {DispersionFormula::sellmeier, {cd[0] - 1.0, cd[1], cd[2], cd[3], cd[4]}}; return true;
    case 10: out = {DispersionFormula::power_series, power_terms(cd, {2, -2, -4, -6, -8, -10, -12})}; return true;
    case 11: out = {DispersionFormula::sellmeier, sellmeier_terms(cd, 5, 0.0)}; return true;
    case 12: out = {DispersionFormula::power_series, power_terms(cd, {2, -2, -4, -6, -8, 4, 6})}; return true;
    case 13: out = {DispersionFormula::power_series, power_terms(cd, {2, 4, -2, -4, -6, -8, -10, -12})}; return true;
    default: return false;
  }
}

struct Pending {
  std::string name;
  int formula = 0;
  double nd = NAN;
  std::size_t line = 0;
  std::vector<double> cd;
  bool has_cd = false;
  double min_um = 0.0, max_um = INFINITY;
  std::vector<std::pair<double, double>> extinction;  // (lambda_um, k)
};

}  // namespace

std::vector<OpticalMaterial> parse_agf(const std::string& bytes, const std::string& maker, const std::string& where) {
  const std::string text = decode_text(bytes);
  std::vector<OpticalMaterial> glasses;
  Pending g;
  bool open = false;
  auto finish = [&]() {
    if (!open) return;
    const std::string at = fmt::format("{}:{}", where, g.line);
    if (!g.has_cd) throw Error(at, "glass " + g.name + " has no CD record (dispersion coefficients)");
    Formula f;
    if (!convert(g.formula, g.cd, f))
      throw Error(at,
                  fmt::format("glass {}: dispersion formula {} is not an AGF formula (1 to 13)", g.name, g.formula));
    std::sort(g.extinction.begin(), g.extinction.end());
    OpticalMaterial m = OpticalMaterial::catalogue_glass(maker, g.name, f.formula, f.coefficients, g.min_um * 1e3,
                                                         g.max_um * 1e3, g.extinction);
    // The coefficients must give the catalogue's own nd, where the d line is in range.
    if (std::isfinite(g.nd) && g.nd > 0 && m.in_range(kLambdaD)) {
      const double nd = m.get_index(kLambdaD);
      if (!(std::abs(nd - g.nd) <= 1e-3))
        throw Error(at, fmt::format("glass {}: the CD coefficients give nd = {:.6f}, but the NM record says {}", g.name,
                                    nd, g.nd));
    }
    glasses.push_back(std::move(m));
    open = false;
  };
  const std::vector<std::string> lines = split_lines(text);
  for (std::size_t line_number = 1; line_number <= lines.size(); ++line_number) {
    const std::string& line = lines[line_number - 1];
    const auto w = split_words(line);
    if (w.empty()) continue;
    const std::string at = fmt::format("{}:{}", where, line_number);
    auto number = [&](std::size_t k) -> double {
      if (k >= w.size()) throw Error(at, w[0] + " record has too few values");
      char* e = nullptr;
      const double v = std::strtod(w[k].c_str(), &e);
      if (e != w[k].c_str() + w[k].size() || !std::isfinite(v))
        throw Error(at, w[0] + ": '" + w[k] + "' is not a number");
      return v;
    };
    const std::string key = w[0];
    if (key == "NM") {
      finish();
      if (w.size() < 3) throw Error(at, "NM record needs a name and a formula number");
      g = Pending{};
      g.name = w[1];
      const double formula = number(2);
      if (!(formula >= 0 && formula <= 100) || formula != std::floor(formula))
        throw Error(at, "NM: the formula number must be a whole number 1 to 13, got " + w[2]);
      g.formula = static_cast<int>(formula);
      g.nd = w.size() > 4 ? number(4) : kNaN;
      g.line = line_number;
      open = true;
    } else if (key == "CD" || key == "LD" || key == "IT" || key == "TD" || key == "ED" || key == "OD" || key == "BD" ||
               key == "GC") {
      if (!open) throw Error(at, key + " record before the first glass (NM)");
      if (key == "CD") {
        g.cd.assign(13, 0.0);
        for (std::size_t k = 1; k < w.size() && k <= 13; ++k) g.cd[k - 1] = number(k);
        g.has_cd = true;
      } else if (key == "LD") {
        g.min_um = number(1);
        g.max_um = number(2);
        if (!(g.min_um > 0 && g.max_um > g.min_um))
          throw Error(
              at, fmt::format("LD: the wavelength range must be 0 < min < max, got {} to {} um", g.min_um, g.max_um));
      } else if (key == "IT" && w.size() >= 4) {
        // Internal transmittance tau over a thickness d (mm) at L (um): tau = exp(-4 pi k d / L).
        const double lambda_um = number(1), tau = number(2), d_mm = number(3);
        if (lambda_um > 0 && d_mm > 0 && tau > 0 && tau <= 1)
          g.extinction.emplace_back(lambda_um, -std::log(tau) * lambda_um * 1e-3 / (4 * M_PI * d_mm));
      }
      // TD (thermal data), ED (expansion, density, dPgF), OD, BD, GC: no optical effect here.
    }
    // CC (catalogue comment) and other records: not glass data.
  }
  finish();
  if (glasses.empty()) throw Error(where, "no glasses (NM records) in the catalogue");
  return glasses;
}

namespace {

std::mutex g_dirs_mutex;
std::vector<std::string> g_dirs;

std::string upper_case(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

void add_glass_catalog_dir(const std::string& dir) {
  const std::lock_guard<std::mutex> lock(g_dirs_mutex);
  g_dirs.push_back(dir);
}

void clear_glass_catalog_dirs() {
  const std::lock_guard<std::mutex> lock(g_dirs_mutex);
  g_dirs.clear();
}

std::vector<std::string> glass_catalog_dirs() {
  std::vector<std::string> dirs;
  {
    const std::lock_guard<std::mutex> lock(g_dirs_mutex);
    dirs = g_dirs;
  }
  if (const char* path = std::getenv("POLYOPT_AGF_PATH")) {
    const std::string list = path;
    std::size_t start = 0;
    while (start <= list.size()) {
      std::size_t end = list.find(':', start);
      if (end == std::string::npos) end = list.size();
      if (end > start) dirs.push_back(list.substr(start, end - start));
      start = end + 1;
    }
  }
  return dirs;
}

std::string find_agf_file(const std::string& dir, const std::string& name) {
  // Catalogue files come as SCHOTT.AGF, schott.agf, Schott.agf: the match ignores case.
  std::error_code ec;
  const std::string wanted = upper_case(name + ".agf");
  std::string found;
  for (std::filesystem::directory_iterator it(dir.empty() ? "." : dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string file = it->path().filename().string();
    if (upper_case(file) != wanted || !it->is_regular_file(ec)) continue;
    // Two spellings in one directory: the first in name order, so the choice does not depend on
    // the directory's order.
    if (found.empty() || it->path().string() < found) found = it->path().string();
  }
  return found;
}

void load_glass_catalog(const std::string& path) {
  // A catalogue is a file of a few megabytes at most: a device or a directory is refused before
  // it is read (reading /dev/zero would never end).
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw Error(path, "is not a regular file (an AGF glass catalogue is expected)");
  if (std::filesystem::is_regular_file(path, ec) && std::filesystem::file_size(path, ec) > (std::uintmax_t{256} << 20))
    throw Error(path, "is larger than 256 MiB: not an AGF glass catalogue");
  std::string maker = std::filesystem::path(path).stem().string();
  for (char& c : maker) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  OpticalMaterial::add_catalogue(parse_agf(read_file(path), maker, path));
}

}  // namespace polyopt
