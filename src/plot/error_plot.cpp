// polyopt plot --kind error: where the polynomials are wrong. The image-plane distance between
// the polynomial's and the exact tracer's ray, for rays over field (along y) and pupil (the
// tangential line py and the sagittal line px), as a colour map on a logarithmic scale.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "base/numbers.h"
#include "plot/axes.h"
#include "plot/field_rays.h"
#include "plot/plots.h"

namespace polyopt::plot {
namespace {
constexpr int kFieldCells = 17;
constexpr int kPupilCells = 17;

enum class Cell { error, both_blocked, disagree, not_aimed };
struct Sample {
  Cell kind = Cell::not_aimed;
  double um = NAN;
};
}  // namespace

Plot draw_error(const PlotInput& in) {
  const Lens& lens = in.exact.lens;
  const double field = full_field_mm(lens, 1), lambda = in.wavelengths_nm.front();
  // Sample both maps first: the colour scale spans what was found.
  std::vector<Sample> maps[2];
  double lo = INFINITY, hi = 0, sum2 = 0;
  std::size_t count = 0;
  for (int section = 0; section < 2; ++section)
    for (int i = 0; i < kFieldCells; ++i) {
      const double f = static_cast<double>(i) / (kFieldCells - 1);
      const FieldBeam beam(lens, 0, f * field, lambda, image_distance_of(in));
      for (int j = 0; j < kPupilCells; ++j) {
        const double p = 0.995 * (-1 + 2.0 * j / (kPupilCells - 1));
        Sample s;
        RayIn r;
        if (beam.ray(section == 1 ? p : 0, section == 0 ? p : 0, r)) {
          const TraceResult e = trace_reference(in, r), q = trace_polynomial(in, r);
          if (e.valid() && q.valid()) {
            s.kind = Cell::error;
            s.um = 1000 * std::hypot(q.x - e.x, q.y - e.y);
            if (!std::isfinite(s.um)) s.kind = Cell::disagree;
          } else {
            s.kind = e.valid() == q.valid() ? Cell::both_blocked : Cell::disagree;
          }
        }
        if (s.kind == Cell::error) {
          lo = std::min(lo, std::max(s.um, 1e-4));
          hi = std::max(hi, s.um);
          sum2 += s.um * s.um;
          ++count;
        }
        maps[section].push_back(s);
      }
    }
  // A logarithmic scale over whole decades that holds every error found.
  double decade_lo = std::isfinite(lo) ? std::floor(std::log10(lo)) : -3,
         decade_hi = hi > 0 ? std::ceil(std::log10(hi)) : 0;
  if (decade_hi <= decade_lo) decade_hi = decade_lo + 1;
  auto colour_of = [&](double um) {
    return ramp_colour((std::log10(std::max(um, 1e-4)) - decade_lo) / (decade_hi - decade_lo));
  };

  const double left = 80, top = 70, w = 360, h = 300, gap = 90;
  svg::Document doc(left + 2 * w + gap + 130, top + h + 100);
  doc.title(lens.name + ": polynomial error map");
  std::string method = in.compiled->domain.fitted ? "fit" : "Taylor expansion";
  doc.text({doc.width() / 2, 22},
           fmt::format("{}: |polynomial - exact| on the image plane, {} of degree {}, {:.1f} nm", lens.name, method,
                       in.compiled->degree, lambda),
           {14, "middle", "#222", true});
  json out_maps = json::array();
  for (int section = 0; section < 2; ++section) {
    const double x0 = left + section * (w + gap);
    Axes ax(doc, x0, top, w, h, {0, 1}, {-1, 1});
    const double cw = w / kFieldCells, ch = h / kPupilCells;
    json values = json::array();
    for (int i = 0; i < kFieldCells; ++i)
      for (int j = 0; j < kPupilCells; ++j) {
        const Sample& s = maps[section][i * kPupilCells + j];
        const svg::Point corner{x0 + i * cw, top + h - (j + 1) * ch};
        const char* fill = s.kind == Cell::both_blocked ? "#d9d9d9" : s.kind == Cell::disagree ? "#e7298a" : "#f4f4f4";
        doc.rect(corner, cw + 0.3, ch + 0.3, {"none", s.kind == Cell::error ? colour_of(s.um) : fill});
        values.push_back(finite_or_null(s.um));
      }
    ax.frame("field (fraction of " + fmt::format("{:.2f}", field) + " mm)",
             section == 0 ? "py (normalised pupil)" : "px (normalised pupil)",
             section == 0 ? "tangential rays" : "sagittal rays");
    out_maps.push_back(json{{"section", section == 0 ? "tangential" : "sagittal"},
                            {"field_cells", kFieldCells},
                            {"pupil_cells", kPupilCells},
                            {"error_um", values}});
  }
  // The colour bar, one band per tenth of a decade, labelled at each decade.
  const double bx = left + 2 * w + gap + 20, bw = 18;
  const int bands = static_cast<int>(10 * (decade_hi - decade_lo));
  for (int b = 0; b < bands; ++b)
    doc.rect({bx, top + h - (b + 1) * h / bands}, bw, h / bands + 0.3, {"none", ramp_colour((b + 0.5) / bands)});
  doc.rect({bx, top}, bw, h, {"#444", "none", 1});
  for (double d = decade_lo; d <= decade_hi + 1e-9; d += 1) {
    const double y = top + h - (d - decade_lo) / (decade_hi - decade_lo) * h;
    doc.line({bx + bw, y}, {bx + bw + 4, y}, {"#444", "none", 1});
    doc.text({bx + bw + 7, y + 3.5}, fmt::format("{:g}", std::pow(10.0, d)), {10});
  }
  doc.text({bx + bw / 2, top - 10}, "\u00b5m", {11, "middle"});
  const double ly = top + h + 50;
  doc.rect({left, ly - 8}, 12, 12, {"#444", "#d9d9d9", 0.5});
  doc.text({left + 18, ly + 2}, "blocked in both", {11});
  doc.rect({left + 130, ly - 8}, 12, 12, {"#444", "#e7298a", 0.5});
  doc.text({left + 148, ly + 2}, "vignetting disagrees (one passes)", {11});
  doc.rect({left + 360, ly - 8}, 12, 12, {"#444", "#f4f4f4", 0.5});
  doc.text({left + 378, ly + 2}, "ray not aimed", {11});
  const double rms = count ? std::sqrt(sum2 / count) : kNaN;
  doc.text({left, ly + 26},
           count
               ? fmt::format(
                     "{} rays: RMS {:.3g} \u00b5m, max {:.3g} \u00b5m; colour scale {:g} to {:g} \u00b5m (logarithmic)",
                     count, rms, hi, std::pow(10.0, decade_lo), std::pow(10.0, decade_hi))
               : std::string("no ray passes both the exact tracer and the polynomials"),
           {11});
  Plot plot;
  plot.data = json{{"kind", "error"},
                   {"lens", lens.name},
                   {"method", in.compiled->domain.fitted ? "fit" : "taylor"},
                   {"degree", in.compiled->degree},
                   {"rays", count},
                   {"rms_um", finite_or_null(rms)},
                   {"max_um", hi},
                   {"scale_um", {std::pow(10.0, decade_lo), std::pow(10.0, decade_hi)}},
                   {"maps", out_maps}};
  plot.svg = doc.file();
  plot.svg_element = doc.element();
  return plot;
}

}  // namespace polyopt::plot
