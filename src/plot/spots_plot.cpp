// polyopt plot --kind spots: spot diagrams, exact and polynomial on the same axes.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "base/error.h"
#include "base/numbers.h"
#include "plot/axes.h"
#include "plot/field_rays.h"
#include "plot/plots.h"

namespace polyopt::plot {
namespace {

constexpr double kFields[3] = {0.0, 0.7, 1.0};

/// A hexapolar pattern over the normalised pupil (rings at equal steps of radius, 6 k points on
/// ring k), ending at 99.5 % of the stop radius as the standard ray set does.
std::vector<std::array<double, 2>> hexapolar(int rings) {
  std::vector<std::array<double, 2>> p = {{0, 0}};
  for (int ring = 1; ring <= rings; ++ring)
    for (int s = 0; s < 6 * ring; ++s) {
      const double rho = 0.995 * ring / rings, phi = 2 * M_PI * s / (6 * ring);
      p.push_back({rho * std::cos(phi), rho * std::sin(phi)});
    }
  return p;
}

struct Spot {
  std::vector<std::array<double, 2>> exact, poly;  ///< image points, mm
  double cx = NAN, cy = NAN;                       ///< centroid of the exact spot, mm
  double rms_exact_um = NAN, rms_poly_um = NAN;
};

double rms_about_centroid_um(const std::vector<std::array<double, 2>>& pts) {
  if (pts.empty()) return NAN;
  double cx = 0, cy = 0, s = 0;
  for (const auto& p : pts) cx += p[0], cy += p[1];
  cx /= pts.size();
  cy /= pts.size();
  for (const auto& p : pts) s += (p[0] - cx) * (p[0] - cx) + (p[1] - cy) * (p[1] - cy);
  return 1000 * std::sqrt(s / pts.size());
}

}  // namespace

double image_space_na(const PlotInput& in, double lambda) {
  const FieldBeam beam(in.exact.lens, 0, 0, lambda, image_distance_of(in));
  double na = 0;
  for (double p : {0.5, 0.7, 0.9}) {
    RayIn r;
    if (!beam.ray(0, p, r)) continue;
    const TraceResult t = trace_reference(in, r);
    if (t.valid()) na = std::max(na, std::hypot(t.dx, t.dy) / p);
  }
  return na;
}

Plot draw_spots(const PlotInput& in) {
  const Lens& lens = in.exact.lens;
  const double field = full_field_mm(lens, 1), distance = image_distance_of(in);
  const auto pupil = hexapolar(6);
  const double na = image_space_na(in, in.wavelengths_nm.front());
  const std::size_t rows = in.wavelengths_nm.size();
  const double cell = 250, cell_h = 270, panel = 190, left = 80, top = 70;
  svg::Document doc(left + 3 * cell + 20, top + rows * cell_h + 20);
  doc.title(lens.name + ": spot diagrams");
  doc.text({doc.width() / 2, 22}, lens.name + ": spot diagrams", {14, "middle", "#222", true});
  doc.circle({left + 6, 44}, 2.2, {"none", "#1f5fbf"});
  doc.text({left + 14, 48}, "exact", {11});
  doc.circle({left + 70, 44}, 3, {"#d2442f", "none", 1});
  doc.text({left + 78, 48}, "polynomial", {11});
  doc.circle({left + 170, 44}, 5, {"#888", "none", 1, 1, "3 2"});
  doc.text({left + 180, 48}, na > 0 ? fmt::format("Airy disc (image NA {:.3f})", na) : "Airy disc: no on-axis NA",
           {11});

  Plot plot;
  plot.data = json{{"kind", "spots"}, {"lens", lens.name}, {"image_na", na}};
  json cells = json::array();
  for (std::size_t w = 0; w < rows; ++w) {
    const double lambda = in.wavelengths_nm[w];
    for (int f = 0; f < 3; ++f) {
      Spot spot;
      const FieldBeam beam(lens, 0, kFields[f] * field, lambda, distance);
      for (const auto& p : pupil) {
        RayIn r;
        if (!beam.ray(p[0], p[1], r)) continue;
        const TraceResult e = trace_reference(in, r), q = trace_polynomial(in, r);
        if (e.valid()) spot.exact.push_back({e.x, e.y});
        if (q.valid() && std::isfinite(q.x) && std::isfinite(q.y)) spot.poly.push_back({q.x, q.y});
      }
      spot.rms_exact_um = rms_about_centroid_um(spot.exact);
      spot.rms_poly_um = rms_about_centroid_um(spot.poly);
      // Both spots are drawn about the exact centroid, so a polynomial's shift shows.
      double cx = 0, cy = 0;
      for (const auto& p : spot.exact) cx += p[0], cy += p[1];
      if (!spot.exact.empty()) cx /= spot.exact.size(), cy /= spot.exact.size();
      const double airy_um = na > 0 ? 0.61 * lambda / 1000 / na : kNaN;
      double extent = std::isfinite(airy_um) ? 1.3 * airy_um : 1.0;
      for (const auto& p : spot.exact)
        extent = std::max(extent, 1000 * std::max(std::abs(p[0] - cx), std::abs(p[1] - cy)));
      extent *= 1.1;
      const double x0 = left + f * cell, y0 = top + w * cell_h;
      Axes ax(doc, x0 + 20, y0 + 20, panel, panel, {-extent, extent}, {-extent, extent});
      ax.frame("\u0394x (\u00b5m)", f == 0 ? fmt::format("{:.1f} nm: \u0394y (\u00b5m)", lambda) : "",
               w == 0 ? fmt::format("field {:.0f} % (y = {:.2f} mm)", 100 * kFields[f], kFields[f] * field) : "");
      if (std::isfinite(airy_um)) ax.circle(0, 0, airy_um, {"#888", "none", 1, 1, "3 2"});
      std::size_t outside = 0;
      for (const auto& p : spot.exact) ax.dot(1000 * (p[0] - cx), 1000 * (p[1] - cy), 1.6, {"none", "#1f5fbf"});
      for (const auto& p : spot.poly) {
        const double u = 1000 * (p[0] - cx), v = 1000 * (p[1] - cy);
        outside += !ax.inside(u, v);
        ax.dot(u, v, 2.4, {"#d2442f", "none", 0.8});
      }
      std::string note = spot.exact.empty() ? "no exact ray passes"
                                            : fmt::format("RMS {:.3g} \u00b5m exact, {:.3g} \u00b5m poly",
                                                          spot.rms_exact_um, spot.rms_poly_um);
      doc.text({x0 + 20 + panel / 2, y0 + 20 + panel + 46}, note, {10, "middle"});
      if (outside)
        doc.text({x0 + 22, y0 + 32}, fmt::format("{} poly rays off the panel", outside), {9, "start", "#d2442f"});
      cells.push_back(json{{"field", kFields[f]},
                           {"wavelength_nm", lambda},
                           {"exact_rays", spot.exact.size()},
                           {"poly_rays", spot.poly.size()},
                           {"rms_exact_um", finite_or_null(spot.rms_exact_um)},
                           {"rms_poly_um", finite_or_null(spot.rms_poly_um)},
                           {"airy_radius_um", finite_or_null(airy_um)},
                           {"half_range_um", extent}});
    }
  }
  plot.data["cells"] = cells;
  plot.svg = doc.file();
  plot.svg_element = doc.element();
  return plot;
}

}  // namespace polyopt::plot
