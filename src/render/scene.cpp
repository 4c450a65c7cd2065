#include "render/scene.h"

#include <algorithm>

#include "base/error.h"
#include "base/numbers.h"
#include "base/suggest.h"

namespace polyopt {

SceneKind parse_scene(const std::string& name, const std::string& where) {
  if (name == "chart") return SceneKind::chart;
  if (name == "bokeh") return SceneKind::bokeh;
  if (name == "flare") return SceneKind::flare;
  throw Error(where, "unknown scene '" + name + "': expected chart, bokeh or flare" +
                         did_you_mean(name, {"chart", "bokeh", "flare"}, 2));
}

std::array<double, 3> chart_pattern(double cx, double cy) {
  const double white = 0.8, black = 0.03;
  // A Siemens star in the centre: 36 spokes, resolution falls toward its middle.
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

namespace {
/// Where the ray meets primitive p's plane, relative to its centre (or at infinity the slopes
/// toward the source, the limit of the point hit over the distance).
std::array<double, 2> on_plane(const ScenePrimitive& p, double x, double y, double tx, double ty) {
  const bool far = !std::isfinite(p.distance_mm);
  return {(far ? -tx : x - p.distance_mm * tx) - p.centre[0], (far ? -ty : y - p.distance_mm * ty) - p.centre[1]};
}
bool hits(const ScenePrimitive& p, const std::array<double, 2>& q) {
  if (p.shape == ScenePrimitive::Shape::point) return false;  // a camera ray never hits a point
  if (p.shape == ScenePrimitive::Shape::disc) return q[0] * q[0] + q[1] * q[1] < p.half_size[0] * p.half_size[0];
  return !p.bounded || (std::abs(q[0] / p.half_size[0]) <= 1 && std::abs(q[1] / p.half_size[1]) <= 1);
}
}  // namespace

const ScenePrimitive* Scene::first_hit(double x, double y, double dx, double dy) const {
  const double dz = std::sqrt(std::max(1e-12, 1 - dx * dx - dy * dy));
  for (const ScenePrimitive& p : primitives)
    if (hits(p, on_plane(p, x, y, dx / dz, dy / dz))) return &p;
  return nullptr;
}

std::array<double, 3> Scene::radiance(double x, double y, double dx, double dy) const {
  const ScenePrimitive* hit = first_hit(x, y, dx, dy);
  if (!hit) return {0, 0, 0};
  const ScenePrimitive& p = *hit;
  if (p.shape == ScenePrimitive::Shape::disc) return p.rgb;
  const double dz = std::sqrt(std::max(1e-12, 1 - dx * dx - dy * dy));
  const auto q = on_plane(p, x, y, dx / dz, dy / dz);
  const double sx = q[0] / p.half_size[0], sy = q[1] / p.half_size[1];
  std::array<double, 3> f{1, 1, 1};
  if (p.pattern == Pattern::chart) {
    f = chart_pattern(sx, sy);
  } else if (p.pattern == Pattern::texture) {
    // Nearest texel; s = (-1, +1) is the top left corner.
    const Texture& t = textures[static_cast<std::size_t>(p.texture)];
    const int col = std::clamp(static_cast<int>(std::floor(0.5 * (sx + 1) * t.width)), 0, t.width - 1);
    const int row = std::clamp(static_cast<int>(std::floor(0.5 * (1 - sy) * t.height)), 0, t.height - 1);
    const float* texel = &t.rgb[3 * (static_cast<std::size_t>(row) * t.width + col)];
    f = {texel[0], texel[1], texel[2]};
  }
  return {f[0] * p.rgb[0], f[1] * p.rgb[1], f[2] * p.rgb[2]};
}

void sort_near_to_far(Scene& scene) {
  std::stable_sort(scene.primitives.begin(), scene.primitives.end(),
                   [](const ScenePrimitive& a, const ScenePrimitive& b) { return a.distance_mm < b.distance_mm; });
}

Scene builtin_scene(SceneKind kind, double focus_distance_mm, double half_field_tan, double efl_mm) {
  Scene scene;
  const bool finite = std::isfinite(focus_distance_mm);
  if (kind == SceneKind::chart) {
    // The chart fills the field along x on the focused plane (or the directions at infinity).
    ScenePrimitive chart;
    chart.distance_mm = finite ? focus_distance_mm : kInfinity;
    const double half = finite ? focus_distance_mm * half_field_tan : half_field_tan;
    chart.half_size = {half, half};
    chart.bounded = false;
    chart.pattern = Pattern::chart;
    scene.primitives.push_back(chart);
    return scene;
  }
  if (kind == SceneKind::flare) {
    // Two suns: one inside the field (its ghosts and its image), one just outside the field
    // along x (its ghosts only: the lens still sees it). Point lights 10^4 focal lengths away
    // (as good as infinity for the focus: the image moves by f / 10^4), of irradiance 1 at the
    // lens across the beam.
    const double distance = 1e4 * efl_mm;
    const double slopes[2][2] = {{0.45 * half_field_tan, 0.3 * half_field_tan}, {-1.1 * half_field_tan, 0}};
    for (const auto& at : slopes) {
      ScenePrimitive sun;
      sun.shape = ScenePrimitive::Shape::point;
      sun.distance_mm = distance;
      sun.centre = {at[0] * distance, at[1] * distance};
      const double intensity = distance * distance * (1 + at[0] * at[0] + at[1] * at[1]);
      sun.rgb = {intensity, 0.92 * intensity, 0.8 * intensity};
      scene.primitives.push_back(sun);
    }
    return scene;
  }
  // Bokeh: a 3 x 3 grid of disc lights over the field at each of three distances (near, a middle
  // one, and the focus). Disc radius: 0.4 % of the distance (an angular radius of 0.004).
  const double distances[3] = {finite ? 0.3 * focus_distance_mm : 15 * efl_mm,
                               finite ? 0.6 * focus_distance_mm : 60 * efl_mm, finite ? focus_distance_mm : kInfinity};
  const double colours[3][3] = {{4, 2.4, 1.2}, {1.5, 3.5, 1.5}, {1.5, 2.5, 5}};
  for (int k = 0; k < 3; ++k) {
    const double d = distances[k];
    const double scale = std::isfinite(d) ? d : 1;  // mm on the plane per unit slope (1 at infinity)
    const double offset = (k - 1) * 0.12;           // the three grids are staggered so they do not hide each other
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j) {
        ScenePrimitive light;
        light.shape = ScenePrimitive::Shape::disc;
        light.distance_mm = d;
        light.centre = {-(0.6 * i + offset) * half_field_tan * scale, -(0.5 * j + offset) * half_field_tan * scale};
        light.half_size = {0.004 * scale, 0.004 * scale};
        light.rgb = {colours[k][0], colours[k][1], colours[k][2]};
        scene.primitives.push_back(light);
      }
  }
  return scene;
}

}  // namespace polyopt
