// polyopt plot --kind layout: the lens cross-section to scale, with fans of exact rays.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "compile/prescription.h"
#include "plot/axes.h"
#include "plot/field_rays.h"
#include "plot/plots.h"

namespace polyopt::plot {
namespace {

constexpr double kFields[3] = {0.0, 0.7, 1.0};
constexpr int kFanRays = 7;

/// Sag of surface `s` at height t of the section `axis`, the flat annulus beyond its rim when
/// the element's edge is wider (how a lens drawing closes an element whose faces differ in size).
double section_sag(const Surface& s, int axis, double t) {
  const double r = std::clamp(t, -s.semi_diameter, s.semi_diameter) * (1 - 1e-9);
  const double z = axis == 0 ? surface_sag(s, r, 0.0) : surface_sag(s, 0.0, r);
  return std::isfinite(z) ? z : 0.0;
}

struct SectionGeometry {
  std::vector<double> vertex_z;  ///< mm, first vertex at 0
  double image_z = 0;
  double lead = 0;         ///< how far before the first vertex the rays are drawn from
  double half_height = 0;  ///< mm, what the panel must show either side of the axis
};

SectionGeometry section_geometry(const Lens& lens, double image_distance, int axis) {
  SectionGeometry g;
  double z = 0, z_min = 0, z_max = 0;
  for (const Surface& s : lens.surfaces) {
    g.vertex_z.push_back(z);
    for (double t : {-s.semi_diameter, 0.0, s.semi_diameter}) {
      z_min = std::min(z_min, z + section_sag(s, axis, t));
      z_max = std::max(z_max, z + section_sag(s, axis, t));
    }
    g.half_height = std::max(g.half_height, s.semi_diameter * (s.stop ? 1.25 : 1.0));
    z += s.thickness;
  }
  g.image_z = g.vertex_z.back() + image_distance;
  z_max = std::max(z_max, g.image_z);
  z_min = std::min(z_min, g.image_z);
  const double length = z_max - z_min;
  g.lead = 0.2 * length;
  if (!lens.object_at_infinity) g.lead = std::min(g.lead, lens.object_distance_mm);
  g.half_height = std::max(g.half_height, 1.05 * full_field_mm(lens, axis));
  return g;
}

}  // namespace

Plot draw_layout(const PlotInput& in) {
  const Lens& lens = in.exact.lens;
  const double image_distance = image_distance_of(in);
  const double lambda = in.wavelengths_nm.front();
  std::vector<int> axes = {1};
  if (is_anamorphic(lens)) axes.push_back(0);

  // Panel sizes: to scale, 860 px wide, as tall as the lens's aspect asks (within limits).
  const double width = 960, panel_w = 860, left = 70;
  std::vector<SectionGeometry> geometry;
  std::vector<double> panel_h;
  for (int axis : axes) {
    geometry.push_back(section_geometry(lens, image_distance, axis));
    const SectionGeometry& g = geometry.back();
    const double z_lo = std::min(-g.lead, g.image_z), z_hi = std::max(g.vertex_z.back(), g.image_z);
    panel_h.push_back(std::clamp(panel_w * 2.2 * g.half_height / (z_hi - z_lo + g.lead * 0.1), 180.0, 520.0));
  }
  double height = 60;
  for (double h : panel_h) height += h + 80;
  svg::Document doc(width, height);
  doc.title(lens.name + ": layout with exact rays");
  doc.text({width / 2, 22}, lens.name, {14, "middle", "#222", true});

  Plot plot;
  plot.data = json{{"kind", "layout"}, {"lens", lens.name}, {"wavelength_nm", lambda}};
  json sections = json::array();
  double top = 60;
  for (std::size_t k = 0; k < axes.size(); ++k) {
    const int axis = axes[k];
    const SectionGeometry& g = geometry[k];
    const char* axis_name = axis == 0 ? "x" : "y";
    const double z_lo = std::min(-g.lead, g.image_z), z_hi = std::max(g.vertex_z.back(), g.image_z);
    Axes ax(doc, left, top, panel_w, panel_h[k], padded({z_lo, z_hi}, 0.03),
            {-1.1 * g.half_height, 1.1 * g.half_height});
    ax.equal_aspect();
    ax.frame("z (mm)", fmt::format("{} (mm)", axis_name),
             fmt::format("{}-z section{}", axis_name,
                         axes.size() > 1 ? (axis == 1 ? " (y: vertical)" : " (x: horizontal)") : ""));
    ax.line(ax.x_range().lo, 0, ax.x_range().hi, 0, {"#999", "none", 0.8, 1, "8 3 2 3"});

    // Glass between the faces of each element, then the faces themselves. A face that is flat in
    // this section (a plane, or a cylinder seen across its axis) needs only its two ends.
    auto samples_of = [axis](const Surface& s) {
      const bool flat = s.radius == 0 && !s.is_aspheric();
      const bool across =
          (s.profile == Profile::cylindrical_x && axis == 1) || (s.profile == Profile::cylindrical_y && axis == 0);
      return flat || across ? 1 : 20;
    };
    for (std::size_t i = 0; i + 1 < lens.surfaces.size(); ++i) {
      const Surface &a = lens.surfaces[i], &b = lens.surfaces[i + 1];
      if (a.material.is_air() || a.reflect) continue;
      const double h = std::max(a.semi_diameter, b.semi_diameter);
      std::vector<svg::Point> outline;
      // The faces, plus the points where each meets its flat annulus out to the element's edge.
      auto face_heights = [h, &samples_of](const Surface& s) {
        std::vector<double> t;
        const int n = samples_of(s);
        if (s.semi_diameter < h) t.push_back(-h);
        for (int j = 0; j <= n; ++j) t.push_back(-s.semi_diameter + 2 * s.semi_diameter * j / n);
        if (s.semi_diameter < h) t.push_back(h);
        return t;
      };
      for (double t : face_heights(a)) outline.push_back(ax.at(g.vertex_z[i] + section_sag(a, axis, t), t));
      const auto back = face_heights(b);
      for (auto it = back.rbegin(); it != back.rend(); ++it)
        outline.push_back(ax.at(g.vertex_z[i + 1] + section_sag(b, axis, *it), *it));
      doc.polygon(outline, {"none", "#bcd7ee", 1, 0.85});
    }
    json surfaces = json::array();
    for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
      const Surface& s = lens.surfaces[i];
      const double z0 = g.vertex_z[i];
      if (s.stop) {
        const double outer = 1.2 * s.semi_diameter + 1;
        for (double sign : {-1.0, 1.0}) ax.line(z0, sign * s.semi_diameter, z0, sign * outer, {"#111", "none", 3});
      } else {
        std::vector<std::array<double, 2>> face;
        const int samples = samples_of(s);
        for (int j = 0; j <= samples; ++j) {
          const double t = -s.semi_diameter + 2 * s.semi_diameter * j / samples;
          face.push_back({z0 + section_sag(s, axis, t), t});
        }
        ax.polyline(face, {s.reflect ? "#555" : "#2b4c6f", "none", s.reflect ? 2.5 : 1.2});
      }
      if (s.obscuration > 0) {
        // The central obscuration: the face drawn thick and black across the disc.
        std::vector<std::array<double, 2>> disc;
        for (int j = 0; j <= 16; ++j) {
          const double t = s.obscuration * (2.0 * j / 16 - 1);
          disc.push_back({z0 + section_sag(s, axis, t), t});
        }
        ax.polyline(disc, {"#111", "none", 4});
      }
      ax.dot(z0, 0, 1.8, {"none", "#2b4c6f"});
      json surface{{"index", i}, {"z_mm", z0}, {"vertex_px", {ax.px(z0), ax.py(0)}}, {"stop", s.stop}};
      if (s.obscuration > 0) surface["obscuration_mm"] = s.obscuration;
      surfaces.push_back(surface);
    }
    // The image plane, as tall as the field.
    const double field = full_field_mm(lens, axis);
    ax.line(g.image_z, -field, g.image_z, field, {"#111", "none", 2});

    // Fans of exact rays from three field points through the whole pupil, coloured by field.
    json rays = json::array();
    bool aimed[3] = {false, false, false};
    for (int f = 0; f < 3; ++f) {
      const double h = kFields[f] * field;
      const FieldBeam beam(lens, axis == 0 ? h : 0, axis == 1 ? h : 0, lambda, image_distance);
      aimed[f] = beam.ok();
      if (!beam.ok()) continue;
      for (int r = 0; r < kFanRays; ++r) {
        const double p = 0.995 * (-1 + 2.0 * r / (kFanRays - 1));
        RayIn ray;
        if (!beam.ray(axis == 0 ? p : 0, axis == 1 ? p : 0, ray)) continue;
        std::vector<std::array<double, 2>> hits;
        TraceOptions o = in.exact.options;
        o.hits = &hits;
        const TraceResult t = trace_exact(lens, ray, o);
        const double dz = std::sqrt(std::max(0.0, 1 - ray.dx * ray.dx - ray.dy * ray.dy));
        const double u = axis == 0 ? ray.x : ray.y, du = axis == 0 ? ray.dx : ray.dy;
        std::vector<std::array<double, 2>> path = {{-g.lead, u - g.lead * du / dz}};
        for (std::size_t i = 0; i < hits.size(); ++i) {
          if (std::isnan(hits[i][0])) break;
          const Surface& s = lens.surfaces[i];
          path.push_back({g.vertex_z[i] + surface_sag(s, hits[i][0], hits[i][1]), hits[i][axis]});
        }
        const double end = axis == 0 ? t.x : t.y;
        if (t.valid()) path.push_back({g.image_z, end});
        ax.polyline(path, {field_colour(f), "none", 0.9, t.valid() ? 0.9 : 0.3});
        json j{{"field", kFields[f]}, {"pupil", p}, {"ray_in", {ray.x, ray.y, ray.dx, ray.dy}}, {"passed", t.valid()}};
        if (t.valid()) j["end_mm"] = {t.x, t.y}, j["end_px"] = {ax.px(g.image_z), ax.py(end)};
        rays.push_back(j);
      }
    }
    // Legend: the field points' image heights.
    for (int f = 0; f < 3; ++f) {
      const svg::Point at{left + 10 + 290.0 * f, top + panel_h[k] + 50};
      doc.line(at, {at[0] + 22, at[1]}, {field_colour(f), "none", 2.5});
      doc.text({at[0] + 28, at[1] + 4},
               fmt::format("{:.0f} % field ({:.2f} mm){}", 100 * kFields[f], kFields[f] * field,
                           aimed[f] ? "" : ": no chief ray found"),
               {11});
    }
    sections.push_back(json{{"axis", axis_name},
                            {"px_per_mm", (ax.px(1) - ax.px(0))},
                            {"surfaces", surfaces},
                            {"image_plane", {{"z_mm", g.image_z}, {"x_px", ax.px(g.image_z)}}},
                            {"rays", rays}});
    top += panel_h[k] + 80;
  }
  plot.data["sections"] = sections;
  plot.svg = doc.file();
  plot.svg_element = doc.element();
  return plot;
}

}  // namespace polyopt::plot
