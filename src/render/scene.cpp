#include "render/scene.h"

#include <algorithm>

#include "base/error.h"
#include "base/suggest.h"

namespace polyopt {

SceneKind parse_scene(const std::string& name, const std::string& where) {
  if (name == "chart") return SceneKind::chart;
  if (name == "bokeh") return SceneKind::bokeh;
  throw Error(where,
              "unknown scene '" + name + "': expected chart or bokeh" + did_you_mean(name, {"chart", "bokeh"}, 2));
}

namespace {

/// The chart at chart coordinates (cx, cy), +-1 = the half field along x.
std::array<double, 3> chart(double cx, double cy) {
  const double white = 0.8, black = 0.03;
  // A Siemens star in the centre: 36 spokes, resolution falls toward its
  // middle.
  const double r = std::hypot(cx, cy);
  if (r < 0.22) {
    const double phi = std::atan2(cy, cx);
    const double v = std::sin(36 * phi) > 0 ? white : black;
    return {v, v, v};
  }
  // Colour patches along the horizontal: lateral colour shows at their edges.
  if (std::abs(cy) < 0.06 && std::abs(cx) > 0.3 && std::abs(cx) < 0.9) {
    const int patch = static_cast<int>(std::floor((std::abs(cx) - 0.3) / 0.2));
    if (patch == 0) return {0.8, 0.05, 0.05};
    if (patch == 1) return {0.05, 0.8, 0.05};
    return {0.05, 0.05, 0.8};
  }
  // A grid every 0.125: distortion bends it.
  const double gx = std::abs(cx / 0.125 - std::round(cx / 0.125)), gy = std::abs(cy / 0.125 - std::round(cy / 0.125));
  if (gx < 0.06 || gy < 0.06) return {black, black, black};
  // Checkers between the lines in the outer field.
  if (r > 0.6 && (static_cast<long>(std::floor(cx / 0.125)) + static_cast<long>(std::floor(cy / 0.125))) % 2 == 0)
    return {0.45, 0.45, 0.45};
  return {white, white, white};
}

}  // namespace

std::array<double, 3> Scene::radiance(double x, double y, double dx, double dy) const {
  const double dz = std::sqrt(std::max(1e-12, 1 - dx * dx - dy * dy));
  const double tx = dx / dz, ty = dy / dz;  // slopes
  if (kind == SceneKind::chart) {
    // Followed back to the focused plane (z = -D), or its direction at
    // infinity.
    if (std::isfinite(focus_distance_mm)) {
      const double scale = focus_distance_mm * half_field_tan;
      return chart((x - focus_distance_mm * tx) / scale, (y - focus_distance_mm * ty) / scale);
    }
    return chart(tx / half_field_tan, ty / half_field_tan);
  }
  // Bokeh: a 3 x 3 grid of disc lights over the field at each of three
  // distances (near, a middle one, and the focus), the nearest hit wins. Disc
  // radius: 0.4 % of the distance.
  const double focus = std::isfinite(focus_distance_mm) ? focus_distance_mm : INFINITY;
  const double distances[3] = {std::isfinite(focus) ? 0.3 * focus : 15 * efl_mm,
                               std::isfinite(focus) ? 0.6 * focus : 60 * efl_mm, focus};
  const double colours[3][3] = {{4, 2.4, 1.2}, {1.5, 3.5, 1.5}, {1.5, 2.5, 5}};
  for (int k = 0; k < 3; ++k) {
    const double d = distances[k];
    const double offset = (k - 1) * 0.12;  // the three grids are staggered so they do not hide each other
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j) {
        const double ax = (0.6 * i + offset) * half_field_tan, ay = (0.5 * j + offset) * half_field_tan;
        const double radius = 0.004;  // as a slope: the disc's angular radius
        double ex, ey;
        if (std::isfinite(d)) {
          ex = (x - d * tx) / d + ax,
          ey = (y - d * ty) / d + ay;  // the hit point over d, minus the light's
        } else {
          ex = tx + ax, ey = ty + ay;
        }
        if (ex * ex + ey * ey < radius * radius) return {colours[k][0], colours[k][1], colours[k][2]};
      }
  }
  return {0, 0, 0};
}

}  // namespace polyopt
