// The pictures of a lens (polyopt plot, polyopt report): what each kind draws, the inputs they
// share, and the table of kinds. Each kind lives in its own file, src/plot/KIND_plot.cpp, and is
// one row of the table in plots.cpp.
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "compile/compiler.h"
#include "optics/surface.h"

namespace polyopt::plot {

using json = nlohmann::ordered_json;

/// What a plot drew: the SVG, and the geometry behind it (data units and canvas px) for tests
/// and for `polyopt plot --json`.
struct Plot {
  std::string svg;          ///< a complete SVG document
  std::string svg_element;  ///< the <svg> element alone, for inlining
  json data;
};

/// The inputs of every plot: the lens, its compiled polynomials (null for kinds that draw the
/// exact tracer only), and the wavelengths to draw.
struct PlotInput {
  const Lens* lens = nullptr;
  const CompiledLens* compiled = nullptr;
  std::vector<double> wavelengths_nm;  ///< first = lambda0
  /// The exact tracer's lens and options that put its image plane where the polynomials' is.
  ExactReference exact;
};

/// The exact tracer's image plane: mm after the last vertex.
double image_distance_of(const PlotInput& input);
/// One ray through the exact tracer (to the polynomials' image plane) and through the polynomials.
/// With `check_rims` false the exact ray passes every rim and the stop (where a chief ray lands
/// is a property of the design, whether or not a rim vignettes it).
TraceResult trace_reference(const PlotInput& input, const RayIn& ray, bool check_rims = true);
TraceResult trace_polynomial(const PlotInput& input, const RayIn& ray);

/// Image-side numerical aperture of the on-axis beam at `lambda_nm`: the largest direction sine
/// of its exact rays on the image plane, scaled to the full stop (0 when no ray passes).
double image_space_na(const PlotInput& input, double lambda_nm);

inline json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// The input for `lens` with `compiled` (may be null): wavelengths lambda0, or with `spectral`
/// the F and C lines about it (486.13, lambda0, 656.27 nm). Throws Error on a wavelength outside
/// the glasses' range (check_wavelength).
PlotInput make_input(const Lens& lens, const CompiledLens* compiled, double lambda0_nm, bool spectral);

struct PlotKind {
  const char* name;
  const char* help;
  bool needs_polynomial;  ///< the kind compares the polynomials with the exact tracer
  Plot (*draw)(const PlotInput& input);
};

/// The kinds, in the order `polyopt plot --help` and the report list them.
const std::vector<PlotKind>& plot_kinds();
/// The kind called `name`; throws Error("--kind", ...) with "did you mean" otherwise.
const PlotKind& find_plot_kind(const std::string& name);

Plot draw_layout(const PlotInput& input);
Plot draw_spots(const PlotInput& input);
Plot draw_fans(const PlotInput& input);
Plot draw_distortion(const PlotInput& input);
Plot draw_vignetting(const PlotInput& input);
Plot draw_error(const PlotInput& input);

}  // namespace polyopt::plot
