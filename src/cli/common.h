// What several subcommands share: the compile options, the JSON forms of accuracy and
// paraxial data, and how an input file is recognised.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <string>

#include "compile/compiler.h"
#include "compile/ray_set.h"
#include "optics/paraxial.h"

namespace polyopt::cli {

using json = nlohmann::ordered_json;

/// The file name without its directory and last extension: the NAME of NAME.poly and NAME.cl.
std::string stem_of(const std::string& path);

/// A blob by its magic, or by its name: a NAME.poly that is not a blob is reported as such
/// ("not a polyopt blob") rather than as invalid JSON.
bool looks_like_blob(const std::string& path);

inline json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// Options shared by the subcommands that compile.
struct CompileFlags {
  int degree = 5;
  bool spectral = false, reverse = false, lambert = false;
  double wavelength = NAN;
  std::string focus;
  bool prune_apertures = false;
  int aperture_degree = 0;
  double prune_um = 0;
  bool fit = false;
  int max_terms = 0, train_rays = 20000;
  std::uint64_t seed = 1;
  std::string fit_variables = "pupil-angle";
  double fit_pupil_mm = NAN;
  std::string fit_rim_stretch = "auto";
  /// Declares the options; `all` = false leaves out those that change what is compiled beyond
  /// degree, wavelength and fitting (for eval, which takes them from its input).
  void add(CLI::App* app, bool all = true);
  CompileOptions options() const;
};

/// CPU accuracy of the compiled polynomials against the exact tracer over the standard rays.
Accuracy standard_accuracy(const Lens& lens, const CompiledLens& c, int rays);

json accuracy_json(const Accuracy& a);
json paraxial_json(const ParaxialData& p);

}  // namespace polyopt::cli
