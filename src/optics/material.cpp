#include "optics/material.h"

#include <algorithm>
#include <array>
#include <mutex>
#include <cassert>
#include <cctype>
#include <cstdlib>
#include <string_view>
#include <unordered_map>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "base/error.h"
#include "base/suggest.h"

namespace polyopt {

// src/optics/glass_catalog.json (built by scripts/build_glass_catalog.py), compiled into the
// library by scripts/embed.cmake.
std::string_view embedded_glass_catalog();

namespace {

// When several makers list the same name (F2 is in SCHOTT, CDGM and HIKARI), a name without a
// "MAKER:" prefix means the first maker of this list that has it: SCHOTT's names are the
// historical reference that the others copied, then the rest in the catalogue's own order.
// "CDGM:F2" or "HIKARI:F2" select the others.
constexpr std::array<std::string_view, 6> kMakerPreference = {"SCHOTT", "OHARA", "HOYA", "CDGM", "HIKARI", "SUMITA"};

std::size_t maker_rank(std::string_view maker) {
  const auto it = std::find(kMakerPreference.begin(), kMakerPreference.end(), maker);
  return static_cast<std::size_t>(it - kMakerPreference.begin());
}

/// The lookup key of a name: upper case, without blanks and underscores ('-' still matters,
/// "NBK7" is not "N-BK7").
std::string lookup_key(std::string_view name) {
  std::string key;
  for (const char ch : name) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isspace(c) || c == '_') continue;
    key += static_cast<char>(std::toupper(c));
  }
  return key;
}

/// Orders `candidates` so that, among names equally far from `key`, the ones sharing a longer
/// prefix with it come first (for "N-BK8", "N-BK10" before "N-BAK1"); did_you_mean keeps this
/// order for ties.
std::vector<std::string> by_shared_prefix(const std::string& key, std::vector<std::string> candidates) {
  const auto shared = [&key](const std::string& name) {
    std::size_t i = 0;
    while (i < key.size() && i < name.size() &&
           std::toupper(static_cast<unsigned char>(name[i])) == static_cast<unsigned char>(key[i]))
      ++i;
    return i;
  };
  std::stable_sort(candidates.begin(), candidates.end(),
                   [&shared](const std::string& a, const std::string& b) { return shared(a) > shared(b); });
  return candidates;
}

}  // namespace

/// Builds OpticalMaterials from the catalogue's JSON records (a friend of OpticalMaterial).
struct CatalogueLoader {
  static OpticalMaterial glass(const nlohmann::json& record, const std::vector<std::vector<double>>& grids) {
    OpticalMaterial m;
    m.name_ = record.at("n").get<std::string>();
    m.maker_ = record.at("m").get<std::string>();
    const auto formula = record.at("f").get<std::string>();
    assert(formula == "sellmeier" || formula == "power_series");
    m.formula_ = formula == "sellmeier" ? DispersionFormula::sellmeier : DispersionFormula::power_series;
    m.coefficients_ = record.at("c").get<std::vector<double>>();
    const auto range_um = record.at("r").get<std::array<double, 2>>();
    m.min_lambda_nm_ = range_um[0] * 1e3;
    m.max_lambda_nm_ = range_um[1] * 1e3;
    if (record.contains("kg")) {
      const auto& grid = grids.at(record.at("kg").get<std::size_t>());
      const auto k = record.at("k").get<std::vector<double>>();
      assert(k.size() == grid.size());
      for (std::size_t i = 0; i < k.size(); ++i) m.extinction_.emplace_back(grid[i], k[i]);
    }
    return m;
  }
};

namespace {

struct Catalogue {
  std::vector<OpticalMaterial> glasses;      // catalogue order
  std::vector<std::string> qualified_names;  // "MAKER:NAME", catalogue order
  // lookup key -> indices into `glasses`, in kMakerPreference order
  std::unordered_map<std::string, std::vector<std::size_t>> by_key;
  std::vector<std::string> makers;  // as spelled in the catalogue, in kMakerPreference order
  std::vector<std::string> names;   // one display name per key, preferred maker first

  const OpticalMaterial* find(const std::string& key, const std::string& maker) const {
    const auto it = by_key.find(key);
    if (it == by_key.end()) return nullptr;
    for (const std::size_t i : it->second)
      if (maker.empty() || lookup_key(glasses[i].maker()) == maker) return &glasses[i];
    return nullptr;
  }
};

Catalogue load_catalogue() {
  const auto json = nlohmann::json::parse(embedded_glass_catalog());
  const auto grids = json.at("k_grids").get<std::vector<std::vector<double>>>();
  Catalogue cat;
  for (const auto& record : json.at("glasses")) {
    cat.glasses.push_back(CatalogueLoader::glass(record, grids));
    const auto& g = cat.glasses.back();
    assert(maker_rank(g.maker()) < kMakerPreference.size());
    cat.qualified_names.push_back(g.maker() + ":" + g.name());
    cat.by_key[lookup_key(g.name())].push_back(cat.glasses.size() - 1);
  }
  for (auto& [key, indices] : cat.by_key)
    std::stable_sort(indices.begin(), indices.end(), [&cat](std::size_t a, std::size_t b) {
      return maker_rank(cat.glasses[a].maker()) < maker_rank(cat.glasses[b].maker());
    });
  for (const auto maker : kMakerPreference) {
    bool present = false;
    for (const auto& g : cat.glasses) {
      if (g.maker() != maker) continue;
      present = true;
      const auto& first = cat.glasses[cat.by_key.at(lookup_key(g.name())).front()];
      if (&first == &g) cat.names.push_back(g.name());
    }
    if (present) cat.makers.emplace_back(maker);
  }
  return cat;
}

const Catalogue& catalogue_data() {
  // Parsed on first use; C++11 guarantees the initialisation runs once, thread-safely.
  static const Catalogue catalogue = load_catalogue();
  return catalogue;
}

}  // namespace

OpticalMaterial::OpticalMaterial() = default;

namespace {

std::mutex g_user_mutex;
std::vector<OpticalMaterial> g_user_glasses;  // the latest catalogue first

}  // namespace

OpticalMaterial OpticalMaterial::catalogue_glass(std::string maker, std::string name, DispersionFormula formula,
                                                 std::vector<double> coefficients, double min_lambda_nm,
                                                 double max_lambda_nm,
                                                 std::vector<std::pair<double, double>> extinction) {
  OpticalMaterial m;
  m.maker_ = std::move(maker);
  m.name_ = std::move(name);
  m.formula_ = formula;
  m.coefficients_ = std::move(coefficients);
  m.min_lambda_nm_ = min_lambda_nm;
  m.max_lambda_nm_ = max_lambda_nm;
  m.extinction_ = std::move(extinction);
  return m;
}

void OpticalMaterial::add_catalogue(const std::vector<OpticalMaterial>& glasses) {
  const std::lock_guard<std::mutex> lock(g_user_mutex);
  g_user_glasses.insert(g_user_glasses.begin(), glasses.begin(), glasses.end());
}

void OpticalMaterial::clear_user_catalogues() {
  const std::lock_guard<std::mutex> lock(g_user_mutex);
  g_user_glasses.clear();
}

OpticalMaterial::OpticalMaterial(const std::string& name) {
  const std::string key = lookup_key(name);
  if (key == "AIR") return;
  if (key.empty()) throw Error("empty glass name");
  const auto& cat = catalogue_data();

  // Split an optional "MAKER:" prefix.
  std::string maker;
  std::string glass_key = key;
  if (const auto colon = key.find(':'); colon != std::string::npos) {
    maker = key.substr(0, colon);
    glass_key = key.substr(colon + 1);
    bool user_maker = false;
    {
      const std::lock_guard<std::mutex> lock(g_user_mutex);
      for (const OpticalMaterial& g : g_user_glasses) user_maker = user_maker || lookup_key(g.maker()) == maker;
    }
    if (!user_maker && std::find(cat.makers.begin(), cat.makers.end(), maker) == cat.makers.end())
      throw Error("unknown glass maker '" + name.substr(0, name.find(':')) + "' in '" + name + "'" +
                  did_you_mean(maker, cat.makers));
  }

  // User catalogues (AGF files) first.
  {
    const std::lock_guard<std::mutex> lock(g_user_mutex);
    for (const OpticalMaterial& g : g_user_glasses)
      if (lookup_key(g.name()) == glass_key && (maker.empty() || lookup_key(g.maker()) == maker)) {
        *this = g;
        return;
      }
  }

  if (const OpticalMaterial* glass = cat.find(glass_key, maker)) {
    *this = *glass;
    return;
  }

  if (maker.empty())
    throw Error("unknown glass '" + name + "'" + did_you_mean(glass_key, by_shared_prefix(glass_key, cat.names)));

  // A known maker without that name: offer the makers that do have it, then near names.
  std::vector<std::string> suggestions;
  if (const auto it = cat.by_key.find(glass_key); it != cat.by_key.end())
    for (const std::size_t i : it->second) suggestions.push_back(cat.qualified_names[i]);
  std::vector<std::string> same_maker;
  for (const auto& g : cat.glasses)
    if (lookup_key(g.maker()) == maker) same_maker.push_back(g.name());
  for (const auto& near : nearest_names(glass_key, by_shared_prefix(glass_key, same_maker)))
    if (suggestions.size() < 3) suggestions.push_back(maker + ":" + near);
  throw Error("unknown glass '" + name + "'" + did_you_mean(suggestions));
}

OpticalMaterial OpticalMaterial::constant(double n) {
  if (!(n >= 1.0) || !std::isfinite(n))
    throw Error(fmt::format("refractive index {} is not a finite number of at least 1", n));
  OpticalMaterial m;
  m.name_ = n == 1.0 ? "air" : fmt::format("n={}", n);
  m.coefficients_ = {n};
  return m;
}

OpticalMaterial OpticalMaterial::from_abbe(double nd, double vd) {
  if (!(nd >= 1.0) || !std::isfinite(nd))
    throw Error(fmt::format("glass nd = {} is not a finite index of at least 1", nd));
  if (!(vd > 0.0) || !std::isfinite(vd))
    throw Error(fmt::format("glass vd = {} is not a finite, positive Abbe number", vd));
  // n = A + B / L^2 (L in um): n(F) - n(C) = B (1/LF^2 - 1/LC^2) = (nd - 1) / vd fixes B,
  // n(d) = nd fixes A.
  const auto inverse_square = [](double lambda_nm) { return 1.0 / (lambda_nm * 1e-3 * (lambda_nm * 1e-3)); };
  const double b = (nd - 1.0) / vd / (inverse_square(kLambdaF) - inverse_square(kLambdaC));
  const double a = nd - b * inverse_square(kLambdaD);
  OpticalMaterial m;
  m.name_ = fmt::format("nd={},vd={}", nd, vd);
  m.formula_ = DispersionFormula::cauchy;
  m.coefficients_ = {a, b};
  return m;
}

double OpticalMaterial::internal_transmittance(double lambda_nm, double path_mm) const {
  assert(lambda_nm > 0.0 && path_mm >= 0.0);
  if (extinction_.empty()) return 1.0;
  return std::exp(-absorption_coefficient(lambda_nm) * path_mm);
}

std::vector<std::string> OpticalMaterial::catalogue_names() { return catalogue_data().qualified_names; }

std::vector<OpticalMaterial> OpticalMaterial::catalogue() { return catalogue_data().glasses; }

}  // namespace polyopt
