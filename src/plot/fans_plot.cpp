// polyopt plot --kind fans: transverse ray aberration against pupil coordinate, tangential
// (y error against py) and sagittal (x error against px), exact and polynomial.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "base/numbers.h"
#include "plot/axes.h"
#include "plot/field_rays.h"
#include "plot/plots.h"

namespace polyopt::plot {
namespace {
constexpr double kFields[3] = {0.0, 0.7, 1.0};
constexpr int kSamples = 25;
}  // namespace

Plot draw_fans(const PlotInput& in) {
  const Lens& lens = in.exact.lens;
  const double field = full_field_mm(lens, 1), distance = image_distance_of(in);
  const double cell_w = 280, cell_h = 230, left = 80, top = 70;
  svg::Document doc(left + 3 * cell_w + 10, top + 2 * cell_h + 50);
  doc.title(lens.name + ": ray aberration fans");
  doc.text({doc.width() / 2, 22}, lens.name + ": transverse ray aberration", {14, "middle", "#222", true});
  // Legend: solid exact, dashed polynomial, one colour per wavelength.
  double lx = left;
  for (double lambda : in.wavelengths_nm) {
    doc.line({lx, 44}, {lx + 20, 44}, {wavelength_colour(lambda), "none", 2});
    doc.text({lx + 24, 48}, fmt::format("{:.1f} nm", lambda), {11});
    lx += 90;
  }
  doc.line({lx + 10, 44}, {lx + 30, 44}, {"#444", "none", 1.5});
  doc.text({lx + 34, 48}, "exact", {11});
  doc.line({lx + 80, 44}, {lx + 100, 44}, {"#444", "none", 1.5, 1, "5 3"});
  doc.text({lx + 104, 48}, "polynomial", {11});

  Plot plot;
  plot.data = json{{"kind", "fans"}, {"lens", lens.name}};
  json fans = json::array();
  for (int f = 0; f < 3; ++f) {
    const double h = kFields[f] * field;
    // The reference point: where the chief ray of lambda0 lands (so lateral colour shows).
    const FieldBeam chief_beam(lens, 0, h, in.wavelengths_nm.front(), distance);
    RayIn chief;
    TraceResult ref;
    if (chief_beam.ray(0, 0, chief)) ref = trace_reference(in, chief);
    for (int section = 0; section < 2; ++section) {  // 0 tangential (y), 1 sagittal (x)
      struct Curve {
        double lambda;
        std::vector<std::array<double, 2>> exact, poly;
      };
      std::vector<Curve> curves;
      double extent = 1e-3;
      for (double lambda : in.wavelengths_nm) {
        const FieldBeam beam(lens, 0, h, lambda, distance);
        Curve c{lambda, {}, {}};
        for (int k = 0; k < kSamples; ++k) {
          const double p = 0.995 * (-1 + 2.0 * k / (kSamples - 1));
          RayIn r;
          const bool aimed = ref.valid() && beam.ray(section == 1 ? p : 0, section == 0 ? p : 0, r);
          const TraceResult e = aimed ? trace_reference(in, r) : TraceResult{};
          const TraceResult q = aimed ? trace_polynomial(in, r) : TraceResult{};
          const double ee = 1000 * (section == 0 ? e.y - ref.y : e.x - ref.x);
          const double qe = 1000 * (section == 0 ? q.y - ref.y : q.x - ref.x);
          c.exact.push_back({p, e.valid() ? ee : kNaN});
          c.poly.push_back({p, q.valid() ? qe : kNaN});
          if (e.valid() && std::isfinite(ee)) extent = std::max(extent, std::abs(ee));
        }
        curves.push_back(c);
      }
      const double x0 = left + f * cell_w, y0 = top + section * cell_h;
      Axes ax(doc, x0 + 10, y0 + 20, cell_w - 50, cell_h - 70, {-1, 1}, padded({-extent, extent}, 0.08));
      ax.frame(section == 0 ? "py (normalised pupil)" : "px (normalised pupil)",
               f == 0 ? (section == 0 ? "tangential \u0394y (\u00b5m)" : "sagittal \u0394x (\u00b5m)") : "",
               section == 0 ? fmt::format("field {:.0f} % (y = {:.2f} mm)", 100 * kFields[f], h) : "");
      ax.line(-1, 0, 1, 0, {"#999", "none", 0.8});
      json jc = json::array();
      for (const Curve& c : curves) {
        ax.polyline(c.exact, {wavelength_colour(c.lambda), "none", 1.8});
        ax.polyline(c.poly, {wavelength_colour(c.lambda), "none", 1.3, 1, "5 3"});
        json ex = json::array(), po = json::array();
        for (std::size_t k = 0; k < c.exact.size(); ++k) {
          ex.push_back(finite_or_null(c.exact[k][1]));
          po.push_back(finite_or_null(c.poly[k][1]));
        }
        jc.push_back(json{{"wavelength_nm", c.lambda}, {"exact_um", ex}, {"poly_um", po}});
      }
      if (!ref.valid())
        doc.text({x0 + cell_w / 2 - 20, y0 + cell_h / 2}, "chief ray blocked", {11, "middle", "#d2442f"});
      fans.push_back(
          json{{"field", kFields[f]}, {"section", section == 0 ? "tangential" : "sagittal"}, {"curves", jc}});
    }
  }
  plot.data["fans"] = fans;
  plot.svg = doc.file();
  plot.svg_element = doc.element();
  return plot;
}

}  // namespace polyopt::plot
