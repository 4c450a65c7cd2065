// polyopt plot --kind vignetting: relative illumination against field, exact and polynomial.
//
// For each field point, a square grid of rays over the first vertex plane (covering the beam
// that fills the stop) is traced; the flux that reaches the image plane is the sum over passing
// rays of their Fresnel transmittance, times the beam's projected area per unit of that plane
// (cos theta for a parallel beam; cos^3 theta / s^2 for a point at distance s). Divided by the
// flux on axis. The image-side area term (cos theta and distortion of the image element) is not
// included: the curve is the flux the lens passes, what vignetting and the pupil's tilt take.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>

#include "base/numbers.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "plot/axes.h"
#include "plot/field_rays.h"
#include "plot/plots.h"

namespace polyopt::plot {
namespace {
constexpr int kFieldSamples = 21;
constexpr int kGrid = 41;

struct Flux {
  double exact = 0, poly = 0;
  std::size_t rays = 0, exact_pass = 0, poly_pass = 0;
};

Flux field_flux(const PlotInput& in, const BatchEvaluator& poly, double h) {
  Flux flux;
  const Lens& lens = in.exact.lens;
  const FieldBeam beam(lens, 0, h, in.wavelengths_nm.front(), image_distance_of(in));
  RayIn chief;
  if (!beam.ray(0, 0, chief)) return flux;
  // The grid covers the beam that fills the stop: the box around where rays aimed at the stop's
  // rim cross the first vertex plane, 10 % wider (no ray outside it can pass the stop). Without
  // a stop, or when the rim rays cannot be aimed, the first surface's rim seen along the beam.
  double x_lo = chief.x, x_hi = chief.x, y_lo = chief.y, y_hi = chief.y;
  bool rim_aimed = true;
  for (int k = 0; k < 16 && rim_aimed; ++k) {
    RayIn r;
    rim_aimed = beam.ray(std::cos(2 * M_PI * k / 16), std::sin(2 * M_PI * k / 16), r);
    x_lo = std::min(x_lo, r.x), x_hi = std::max(x_hi, r.x), y_lo = std::min(y_lo, r.y), y_hi = std::max(y_hi, r.y);
  }
  if (!rim_aimed) {
    const Surface& first = lens.surfaces.front();
    const double sag = std::abs(surface_sag(first, 0.0, first.semi_diameter * (1 - 1e-9)));
    const double tilt =
        std::hypot(chief.dx, chief.dy) / std::sqrt(std::max(1e-12, 1 - chief.dx * chief.dx - chief.dy * chief.dy));
    const double reach = 1.1 * first.semi_diameter + (std::isfinite(sag) ? sag : 0) * std::min(tilt, 20.0);
    x_lo = chief.x - reach, x_hi = chief.x + reach, y_lo = chief.y - reach, y_hi = chief.y + reach;
  }
  const double cx = (x_lo + x_hi) / 2, cy = (y_lo + y_hi) / 2;
  const double half = 0.55 * std::max({x_hi - x_lo, y_hi - y_lo, 1e-6});
  std::vector<RayIn> rays;
  std::vector<double> weights;
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      RayIn r = chief;
      r.x = cx + half * (-1 + 2.0 * i / (kGrid - 1));
      r.y = cy + half * (-1 + 2.0 * j / (kGrid - 1));
      double cos_theta = std::sqrt(std::max(0.0, 1 - r.dx * r.dx - r.dy * r.dy));
      double weight = cos_theta;
      if (!lens.object_at_infinity) {
        // The direction from the object point to this grid point.
        const double s = lens.object_distance_mm;
        const double ox = chief.x - s * chief.dx / cos_theta, oy = chief.y - s * chief.dy / cos_theta;
        const double vx = r.x - ox, vy = r.y - oy, n = std::sqrt(vx * vx + vy * vy + s * s);
        r.dx = vx / n;
        r.dy = vy / n;
        cos_theta = s / n;
        weight = cos_theta * cos_theta * cos_theta / (s * s);
      }
      rays.push_back(r);
      weights.push_back(weight);
    }
  std::vector<TraceResult> poly_out(rays.size());
  poly.evaluate(rays.data(), rays.size(), poly_out.data());
  for (std::size_t k = 0; k < rays.size(); ++k) {
    const TraceResult e = trace_reference(in, rays[k]);
    if (e.valid()) flux.exact += weights[k] * e.transmittance, ++flux.exact_pass;
    if (poly_out[k].valid() && std::isfinite(poly_out[k].transmittance))
      flux.poly += weights[k] * poly_out[k].transmittance, ++flux.poly_pass;
  }
  flux.rays = rays.size();
  // The grid's cell area scales the sum to a flux (mm^2 per ray).
  const double cell = std::pow(2 * half / (kGrid - 1), 2);
  flux.exact *= cell;
  flux.poly *= cell;
  return flux;
}
}  // namespace

Plot draw_vignetting(const PlotInput& in) {
  const Lens& lens = in.exact.lens;
  const BatchEvaluator poly(*in.compiled);
  const double field = full_field_mm(lens, 1);
  std::vector<std::array<double, 2>> exact_curve, poly_curve;
  json samples = json::array();
  const Flux axis = field_flux(in, poly, 0);
  for (int k = 0; k < kFieldSamples; ++k) {
    const double f = static_cast<double>(k) / (kFieldSamples - 1);
    const Flux flux = k == 0 ? axis : field_flux(in, poly, f * field);
    const double re = axis.exact > 0 && flux.rays ? flux.exact / axis.exact : kNaN;
    const double rp = axis.poly > 0 && flux.rays ? flux.poly / axis.poly : kNaN;
    exact_curve.push_back({f, re});
    poly_curve.push_back({f, rp});
    samples.push_back(json{{"field", f},
                           {"exact", finite_or_null(re)},
                           {"poly", finite_or_null(rp)},
                           {"exact_rays_passed", flux.exact_pass},
                           {"poly_rays_passed", flux.poly_pass},
                           {"rays", flux.rays}});
  }
  double hi = 1.05;
  for (const auto& c : {exact_curve, poly_curve})
    for (const auto& p : c)
      if (std::isfinite(p[1])) hi = std::max(hi, std::min(p[1] * 1.05, 2.0));
  const double left = 80, top = 60, w = 560, h = 340;
  svg::Document doc(left + w + 40, top + h + 90);
  doc.title(lens.name + ": relative illumination");
  doc.text({doc.width() / 2, 22},
           fmt::format("{}: relative illumination at {:.1f} nm", lens.name, in.wavelengths_nm.front()),
           {14, "middle", "#222", true});
  Axes ax(doc, left, top, w, h, {0, 1}, {0, hi});
  ax.frame(fmt::format("field (fraction of {:.2f} mm image height)", field), "transmitted flux / on-axis flux", "");
  ax.polyline(exact_curve, {"#1f5fbf", "none", 2.2});
  ax.polyline(poly_curve, {"#d2442f", "none", 1.6, 1, "6 3"});
  for (const auto& p : exact_curve) ax.dot(p[0], p[1], 2.2, {"none", "#1f5fbf"});
  const double ly = top + h + 50;
  doc.line({left, ly}, {left + 22, ly}, {"#1f5fbf", "none", 2.2});
  doc.text({left + 28, ly + 4}, "exact", {11});
  doc.line({left + 90, ly}, {left + 112, ly}, {"#d2442f", "none", 1.6, 1, "6 3"});
  doc.text({left + 118, ly + 4}, "polynomial", {11});
  doc.text({left, ly + 24},
           fmt::format("{} x {} rays per field point over the first vertex plane, weighted by Fresnel transmittance; "
                       "no image-area term",
                       kGrid, kGrid),
           {10, "start", "#555"});
  Plot plot;
  plot.data = json{{"kind", "vignetting"}, {"lens", lens.name}, {"samples", samples}};
  plot.svg = doc.file();
  plot.svg_element = doc.element();
  return plot;
}

}  // namespace polyopt::plot
