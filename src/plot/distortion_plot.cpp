// polyopt plot --kind distortion: where the real chief rays of a grid of paraxial image points
// land (exact, ignoring rims, and polynomial), and the percent distortion against field,
// 100 (h_real - h_paraxial) / h_paraxial.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "base/numbers.h"
#include "plot/axes.h"
#include "plot/field_rays.h"
#include "plot/plots.h"

namespace polyopt::plot {
namespace {
constexpr int kGrid = 9;
constexpr int kCurve = 21;

struct ChiefPair {
  TraceResult exact, poly;
};

/// The chief ray of the paraxial image point (hx, hy), through the exact tracer and the polynomials.
ChiefPair chief_rays(const PlotInput& in, double hx, double hy, double lambda) {
  const FieldBeam beam(in.exact.lens, hx, hy, lambda, image_distance_of(in), true);
  RayIn r;
  if (!beam.ray(0, 0, r)) return {};
  return {trace_reference(in, r, false), trace_polynomial(in, r)};
}
}  // namespace

Plot draw_distortion(const PlotInput& in) {
  const Lens& lens = in.exact.lens;
  const double lambda = in.wavelengths_nm.front();
  const double hw = lens.sensor_width_mm / 2, hh = lens.sensor_height_mm / 2;
  const double left = 70, top = 60, panel = 400;
  svg::Document doc(left + 2 * panel + 120, top + panel + 80);
  doc.title(lens.name + ": distortion");
  doc.text({doc.width() / 2, 22}, fmt::format("{}: distortion at {:.1f} nm", lens.name, lambda),
           {14, "middle", "#222", true});

  // The grid: rows and columns of paraxial image points over the sensor.
  std::vector<std::vector<ChiefPair>> grid(kGrid, std::vector<ChiefPair>(kGrid));
  double extent_x = hw, extent_y = hh;
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      const double hx = hw * (-1 + 2.0 * i / (kGrid - 1)), hy = hh * (-1 + 2.0 * j / (kGrid - 1));
      grid[i][j] = chief_rays(in, hx, hy, lambda);
      if (grid[i][j].exact.valid()) {
        extent_x = std::max(extent_x, std::abs(grid[i][j].exact.x));
        extent_y = std::max(extent_y, std::abs(grid[i][j].exact.y));
      }
    }
  Axes ax(doc, left, top, panel, panel, padded({-extent_x, extent_x}, 0.05), padded({-extent_y, extent_y}, 0.05));
  ax.equal_aspect();
  ax.frame("x (mm)", "y (mm)", "chief rays of a paraxial grid");
  // The paraxial grid (thin grey), the exact image of it (blue lines), the polynomial's (red dots).
  const svg::Style paraxial_style{"#bbbbbb", "none", 0.8}, exact_style{"#1f5fbf", "none", 1.4};
  for (int i = 0; i < kGrid; ++i) {
    const double u = -1 + 2.0 * i / (kGrid - 1);
    ax.line(hw * u, -hh, hw * u, hh, paraxial_style);
    ax.line(-hw, hh * u, hw, hh * u, paraxial_style);
  }
  json points = json::array();
  for (int i = 0; i < kGrid; ++i) {
    std::vector<std::array<double, 2>> column, row;
    for (int j = 0; j < kGrid; ++j) {
      const TraceResult& c = grid[i][j].exact;
      const TraceResult& r = grid[j][i].exact;
      column.push_back({c.valid() ? c.x : kNaN, c.valid() ? c.y : kNaN});
      row.push_back({r.valid() ? r.x : kNaN, r.valid() ? r.y : kNaN});
    }
    ax.polyline(column, exact_style);
    ax.polyline(row, exact_style);
  }
  for (int i = 0; i < kGrid; ++i)
    for (int j = 0; j < kGrid; ++j) {
      const ChiefPair& p = grid[i][j];
      if (p.poly.valid()) ax.dot(p.poly.x, p.poly.y, 2.2, {"#d2442f", "none", 1});
      points.push_back(json{{"paraxial_mm", {hw * (-1 + 2.0 * i / (kGrid - 1)), hh * (-1 + 2.0 * j / (kGrid - 1))}},
                            {"exact_mm", {finite_or_null(p.exact.x), finite_or_null(p.exact.y)}},
                            {"poly_mm", {finite_or_null(p.poly.x), finite_or_null(p.poly.y)}}});
    }

  // Percent distortion along y, against field (fraction of the 100 % field height).
  const double field = full_field_mm(lens, 1);
  std::vector<std::array<double, 2>> exact_curve, poly_curve;
  double lo = -0.1, hi = 0.1;
  for (int k = 1; k <= kCurve; ++k) {
    const double f = static_cast<double>(k) / kCurve, h = f * field;
    const ChiefPair p = chief_rays(in, 0, h, lambda);
    const double de = p.exact.valid() ? 100 * (p.exact.y - h) / h : kNaN;
    const double dp = p.poly.valid() ? 100 * (p.poly.y - h) / h : kNaN;
    exact_curve.push_back({f, de});
    poly_curve.push_back({f, dp});
    if (std::isfinite(de)) lo = std::min(lo, de), hi = std::max(hi, de);
  }
  Axes curve(doc, left + panel + 100, top, panel, panel, {0, 1}, padded({lo, hi}, 0.08));
  curve.frame(fmt::format("field (fraction of {:.2f} mm)", field), "distortion (%)", "percent distortion along y");
  curve.line(0, 0, 1, 0, {"#999", "none", 0.8});
  curve.polyline(exact_curve, {"#1f5fbf", "none", 2});
  curve.polyline(poly_curve, {"#d2442f", "none", 1.5, 1, "5 3"});
  const double ly = top + panel + 55;
  doc.line({left, ly}, {left + 22, ly}, exact_style);
  doc.text({left + 28, ly + 4}, "exact", {11});
  doc.circle({left + 90, ly}, 2.2, {"#d2442f", "none", 1});
  doc.line({left + 100, ly}, {left + 122, ly}, {"#d2442f", "none", 1.5, 1, "5 3"});
  doc.text({left + 128, ly + 4}, "polynomial", {11});
  doc.line({left + 210, ly}, {left + 232, ly}, paraxial_style);
  doc.text({left + 238, ly + 4}, "paraxial image grid", {11});

  json curve_json = json::array();
  for (std::size_t k = 0; k < exact_curve.size(); ++k)
    curve_json.push_back(json{{"field", exact_curve[k][0]},
                              {"exact_percent", finite_or_null(exact_curve[k][1])},
                              {"poly_percent", finite_or_null(poly_curve[k][1])}});
  Plot plot;
  plot.data = json{{"kind", "distortion"}, {"lens", lens.name}, {"grid", points}, {"curve", curve_json}};
  plot.svg = doc.file();
  plot.svg_element = doc.element();
  return plot;
}

}  // namespace polyopt::plot
