#include "plot/plots.h"

#include <cmath>

#include "base/error.h"
#include "base/suggest.h"
#include "optics/material.h"

namespace polyopt::plot {

PlotInput make_input(const Lens& lens, const CompiledLens* compiled, double lambda0, bool spectral) {
  PlotInput in;
  in.lens = &lens;
  in.compiled = compiled;
  if (compiled) {
    in.exact = exact_reference(lens, *compiled);
    lambda0 = compiled->wavelength_nm;
  } else {
    in.exact.lens = lens;
    in.exact.options.image_distance_mm = lens.surfaces.back().thickness;
  }
  if (std::isnan(lambda0)) lambda0 = lens.wavelength_nm;
  check_wavelength(lens, lambda0);
  in.wavelengths_nm = {lambda0};
  if (spectral) {
    // The F and C lines on either side of lambda0 (the lines chromatic aberration is quoted at).
    in.wavelengths_nm = {kLambdaF, lambda0, kLambdaC};
  }
  return in;
}

double image_distance_of(const PlotInput& in) {
  const double d = in.exact.options.image_distance_mm;
  return std::isnan(d) ? in.exact.lens.surfaces.back().thickness : d;
}

TraceResult trace_reference(const PlotInput& in, const RayIn& ray, bool check_rims) {
  TraceOptions o = in.exact.options;
  o.check_rims = o.check_rims && check_rims;
  return trace_exact(in.exact.lens, ray, o);
}

TraceResult trace_polynomial(const PlotInput& in, const RayIn& ray) { return evaluate_compiled(*in.compiled, ray); }

const std::vector<PlotKind>& plot_kinds() {
  static const std::vector<PlotKind> kinds = {
      {"layout", "Cross-section to scale with exact ray fans from three field points", false, draw_layout},
      {"spots", "Spot diagrams, exact and polynomial, with the Airy disc and RMS radii", true, draw_spots},
      {"fans", "Tangential and sagittal transverse ray-aberration fans", true, draw_fans},
      {"distortion", "Distorted grid and percent distortion against field", true, draw_distortion},
      {"vignetting", "Relative illumination against field, exact and polynomial", true, draw_vignetting},
      {"error", "Polynomial-vs-exact image-plane error over field and pupil", true, draw_error},
  };
  return kinds;
}

const PlotKind& find_plot_kind(const std::string& name) {
  std::vector<std::string> names;
  for (const PlotKind& k : plot_kinds()) {
    if (name == k.name) return k;
    names.push_back(k.name);
  }
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  throw Error("--kind", "unknown plot kind '" + name + "'" + did_you_mean(name, names, 3) + " (kinds: " + list + ")");
}

}  // namespace polyopt::plot
