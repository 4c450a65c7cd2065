#include "render/flare.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "base/error.h"
#include "compile/evaluator.h"
#include "optics/ghost.h"

namespace polyopt {
namespace {

/// `system` with its aperture stop tests stopped down (a ghost meets the stop up to three times).
/// A central obscuration keeps its size: stopped down past it, the stop passes no light, as the
/// exact lens's does.
CompiledLens stopped_down(CompiledLens system, double stop_scale) {
  for (Aperture& a : system.apertures)
    if (a.stop) a.radius *= stop_scale;
  return system;
}

Lens stopped_down(Lens lens, double stop_scale) {
  for (Surface& s : lens.surfaces)
    if (s.stop) s.semi_diameter *= stop_scale;
  return lens;
}

/// Where a ray lands, in pixels of the picture (upright: pixel_sample's mapping inverted), and
/// the flux density it carries per unit entrance area.
struct Landed {
  bool valid = false;
  double px = 0, py = 0;
  double density = 0;  ///< cos(theta) T / r^2 (r = 1 at infinity)
};

/// Adds `flux` spread evenly over the triangle (a, b, c) of pixel coordinates: shared evenly by
/// the pixels whose centres it covers (so that a triangle of a few pixels keeps its flux, however
/// many centres it happens to cover), or all of it in the pixel under its centroid; as
/// irradiance (over the pixel area) times `scale`.
void splat_triangle(Image& image, const Landed& a, const Landed& b, const Landed& c, double flux, double pixel_area_mm2,
                    double scale, const std::array<double, 3>& rgb, int channel) {
  auto add = [&](int x, int y, double value) {
    if (x < 0 || y < 0 || x >= image.width || y >= image.height) return;
    float* pixel = image.at(x, y);
    for (int ch = 0; ch < 3; ++ch)
      if (channel < 0 || ch == channel) pixel[ch] += static_cast<float>(value * rgb[ch]);
  };
  const double area_px = 0.5 * std::abs((b.px - a.px) * (c.py - a.py) - (c.px - a.px) * (b.py - a.py));
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.px, b.px, c.px}) - 0.5)));
  const int x1 = std::min(image.width - 1, static_cast<int>(std::ceil(std::max({a.px, b.px, c.px}) - 0.5)));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.py, b.py, c.py}) - 0.5)));
  const int y1 = std::min(image.height - 1, static_cast<int>(std::ceil(std::max({a.py, b.py, c.py}) - 0.5)));
  // Pixel centres on the same side of all three edges (either orientation: caustics fold).
  auto edge = [](const Landed& p, const Landed& q, double x, double y) {
    return (q.px - p.px) * (y - p.py) - (q.py - p.py) * (x - p.px);
  };
  auto covers = [&](int x, int y) {
    const double cx = x + 0.5, cy = y + 0.5;
    const double e0 = edge(a, b, cx, cy), e1 = edge(b, c, cx, cy), e2 = edge(c, a, cx, cy);
    return (e0 >= 0 && e1 >= 0 && e2 >= 0) || (e0 <= 0 && e1 <= 0 && e2 <= 0);
  };
  long covered = 0;
  if (area_px > 1e-9)
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) covered += covers(x, y);
  if (covered > 0) {
    const double value = flux / (static_cast<double>(covered) * pixel_area_mm2) * scale;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        if (covers(x, y)) add(x, y, value);
  } else {
    const double cx = (a.px + b.px + c.px) / 3, cy = (a.py + b.py + c.py) / 3;
    if (cx >= 0 && cy >= 0) add(static_cast<int>(cx), static_cast<int>(cy), flux / pixel_area_mm2 * scale);
  }
}

}  // namespace

void add_ghosts(Image& image, const RenderPlan& plan, const Lens& lens, const CompiledLens& compiled,
                const RenderOptions& o, const FlareOptions& flare, FlareStats* stats) {
  std::vector<const ScenePrimitive*> lights;
  for (const ScenePrimitive& p : plan.scene.primitives)
    if (p.shape == ScenePrimitive::Shape::point) lights.push_back(&p);
  if (stats) *stats = FlareStats{};
  if (lights.empty() || compiled.ghosts.empty() || lens.surfaces.empty()) return;
  if (compiled.reverse) throw Error("--scene", "ghosts are traced object -> image: they need a forward compile");
  if (flare.grid < 1 || flare.grid > 4096) throw Error("flare grid", fmt::format("{} is not in 1..4096", flare.grid));
  const double radius = flare.entrance_radius_mm > 0 ? flare.entrance_radius_mm : lens.surfaces.front().semi_diameter;
  const int n = flare.grid;
  const double step = 2 * radius / n, cell_area = step * step;
  const double pixel_area = plan.sensor_width_mm / plan.width * plan.sensor_height_mm / plan.height;

  // Each ghost's tracer: its polynomials, or the exact lens along its path.
  struct Ghost {
    std::unique_ptr<BatchEvaluator> poly;
    Lens exact;
    TraceOptions exact_options;
  };
  std::vector<Ghost> ghosts;
  for (const CompiledGhost& g : compiled.ghosts) {
    Ghost t;
    if (o.exact) {
      const ExactReference ref = exact_reference(ghost_lens(lens, g.path), g.system);
      t.exact = stopped_down(ref.lens, o.stop_scale);
      t.exact_options = ref.options;
    } else {
      t.poly = std::make_unique<BatchEvaluator>(stopped_down(g.system, o.stop_scale));
    }
    ghosts.push_back(std::move(t));
  }
  if (stats)
    stats->flux.assign(lights.size(),
                       std::vector<std::vector<double>>(plan.channels, std::vector<double>(ghosts.size())));

  // The grid's cells inside the entrance disc (all four corners).
  auto corner = [&](int i) { return -radius + i * step; };
  std::vector<char> inside(static_cast<std::size_t>(n) * n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = std::max(std::abs(corner(i)), std::abs(corner(i + 1)));
      const double y = std::max(std::abs(corner(j)), std::abs(corner(j + 1)));
      inside[static_cast<std::size_t>(j) * n + i] = x * x + y * y <= radius * radius;
      if (stats && inside[static_cast<std::size_t>(j) * n + i]) stats->entrance_area_mm2 += cell_area;
    }

  std::vector<Landed> landed(static_cast<std::size_t>(n + 1) * (n + 1));
  std::vector<RayIn> rays;
  std::vector<TraceResult> traced;
  std::vector<std::size_t> corners;
  std::vector<double> densities;
  for (std::size_t k = 0; k < lights.size(); ++k) {
    const ScenePrimitive& light = *lights[k];
    const bool at_infinity = !std::isfinite(light.distance_mm);
    for (int c = 0; c < plan.channels; ++c)
      for (std::size_t g = 0; g < ghosts.size(); ++g) {
        // Trace the grid's corners: the rays from the light to each corner inside the disc on the
        // first vertex plane, along the slopes toward the source at infinity, else from the point.
        rays.clear();
        corners.clear();
        densities.clear();
        for (int j = 0; j <= n; ++j)
          for (int i = 0; i <= n; ++i) {
            landed[static_cast<std::size_t>(j) * (n + 1) + i] = Landed{};
            const double x = corner(i), y = corner(j);
            if (x * x + y * y > radius * radius * (1 + 1e-12)) continue;
            const double tx = at_infinity ? -light.centre[0] : (x - light.centre[0]) / light.distance_mm;
            const double ty = at_infinity ? -light.centre[1] : (y - light.centre[1]) / light.distance_mm;
            const double cos_theta = 1 / std::sqrt(1 + tx * tx + ty * ty);
            const RayIn ray{x, y, tx * cos_theta, ty * cos_theta, plan.lambda_nm[c]};
            const ScenePrimitive* hit = plan.scene.first_hit(ray.x, ray.y, ray.dx, ray.dy);
            if (hit && hit->distance_mm < light.distance_mm) continue;
            // Flux per unit entrance area and source strength: irradiance times cos(theta), or
            // intensity times the solid angle cos(theta) / r^2 (r along the ray).
            const double r2 = at_infinity ? 1 : light.distance_mm * light.distance_mm * (1 + tx * tx + ty * ty);
            rays.push_back(ray);
            corners.push_back(static_cast<std::size_t>(j) * (n + 1) + i);
            densities.push_back(cos_theta / r2);
          }
        traced.assign(rays.size(), TraceResult{});
        if (o.exact) {
          for (std::size_t r = 0; r < rays.size(); ++r)
            traced[r] = trace_exact(ghosts[g].exact, rays[r], ghosts[g].exact_options);
        } else {
          ghosts[g].poly->evaluate(rays.data(), rays.size(), traced.data(), static_cast<unsigned>(o.threads));
        }
        if (stats) stats->rays += rays.size();
        for (std::size_t r = 0; r < rays.size(); ++r) {
          const TraceResult& t = traced[r];
          if (!t.valid() || !(t.transmittance > 0)) continue;
          Landed& l = landed[corners[r]];
          l.valid = true;
          l.px = (0.5 - t.x / plan.sensor_width_mm) * plan.width;
          l.py = (0.5 + t.y / plan.sensor_height_mm) * plan.height;
          l.density = densities[r] * t.transmittance;
        }
        // Each cell whose corners pass: two triangles on the sensor.
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < n; ++i) {
            if (!inside[static_cast<std::size_t>(j) * n + i]) continue;
            const Landed& a = landed[static_cast<std::size_t>(j) * (n + 1) + i];
            const Landed& b = landed[static_cast<std::size_t>(j) * (n + 1) + i + 1];
            const Landed& d = landed[static_cast<std::size_t>(j + 1) * (n + 1) + i];
            const Landed& e = landed[static_cast<std::size_t>(j + 1) * (n + 1) + i + 1];
            if (!(a.valid && b.valid && d.valid && e.valid)) continue;
            const double half = 0.5 * cell_area;
            const double f1 = half * (a.density + b.density + e.density) / 3;
            const double f2 = half * (a.density + e.density + d.density) / 3;
            if (stats) {
              ++stats->cells;
              stats->flux[k][c][g] += f1 + f2;
            }
            const int channel = plan.channels == 1 ? -1 : c;
            splat_triangle(image, a, b, e, f1, pixel_area, plan.norm, light.rgb, channel);
            splat_triangle(image, a, e, d, f2, pixel_area, plan.norm, light.rgb, channel);
          }
      }
  }
}

}  // namespace polyopt
