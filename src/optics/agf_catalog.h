// Zemax AGF glass catalogues: NM (name, formula, nd, vd), CD (the formula's coefficients), LD
// (the wavelength range), IT (internal transmittance), TD and ED (thermal and other data, read
// past). Every AGF dispersion formula, L in micrometres, becomes one of OpticalMaterial's:
//   1 Schott        n^2 = a0 + a1 L^2 + a2 L^-2 + a3 L^-4 + a4 L^-6 + a5 L^-8      -> power_series
//   2 Sellmeier 1   n^2 - 1 = K1 L^2/(L^2 - L1) + K2 L^2/(L^2 - L2) + K3 L^2/(L^2 - L3) -> sellmeier
//   3 Herzberger    n = A + B M + C M^2 + D L^2 + E L^4 + F L^6, M = 1/(L^2 - 0.028)   -> herzberger
//   4 Sellmeier 2   n^2 - 1 = A + B1 L^2/(L^2 - l1^2) + B2/(L^2 - l2^2)              -> resonance2
//   5 Conrady       n = n0 + A/L + B/L^3.5                                             -> conrady
//   6 Sellmeier 3   four Sellmeier terms                                               -> sellmeier
//   7 Handbook 1    n^2 = A + B/(L^2 - C) - D L^2                                      -> resonance2
//   8 Handbook 2    n^2 = A + B L^2/(L^2 - C) - D L^2                                  -> resonance2
//   9 Sellmeier 4   n^2 = A + B L^2/(L^2 - C) + D L^2/(L^2 - E)                        -> sellmeier
//  10 Extended      Schott plus a6 L^-10 + a7 L^-12                                    -> power_series
//  11 Sellmeier 5   five Sellmeier terms                                               -> sellmeier
//  12 Extended 2    Schott plus a6 L^4 + a7 L^6                                        -> power_series
//  13 Extended 3    n^2 = a0 + a1 L^2 + a2 L^4 + a3 L^-2 + ... + a8 L^-12              -> power_series
// (the formulas as the Zemax OpticStudio manual defines them).
#pragma once

#include <string>
#include <vector>

#include "optics/material.h"

namespace polyopt {

/// The glasses of an AGF file's text; `maker` names the catalogue ("MAKER:NAME"), `where` the
/// file in messages ("file:line: ...").
std::vector<OpticalMaterial> parse_agf(const std::string& bytes, const std::string& maker, const std::string& where);

/// Reads the AGF file at `path` (its catalogue name is the file name without extension, upper
/// case) and adds its glasses to the lookup (OpticalMaterial::add_catalogue).
void load_glass_catalog(const std::string& path);

/// The directories searched for the catalogues a lens file names by name (Zemax's GCAT): those
/// added with add_glass_catalog_dir (`--glass-catalog-dir`), in order, then those of the
/// environment variable POLYOPT_AGF_PATH (separated by ':'; empty entries skipped).
void add_glass_catalog_dir(const std::string& dir);
void clear_glass_catalog_dirs();
std::vector<std::string> glass_catalog_dirs();

/// The catalogue file of `name` in `dir`: NAME.agf, the name and the extension in any case
/// ("schott.AGF" for SCHOTT); "" when `dir` has none.
std::string find_agf_file(const std::string& dir, const std::string& name);

}  // namespace polyopt
