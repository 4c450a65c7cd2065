// The flat scene both renderers read: rays aimed at known points of the built-in scenes see what
// is there, the nearest primitive hides the ones behind it, textures sit upright.
#include <catch2/catch.hpp>

#include <cmath>

#include "base/error.h"
#include "render/scene.h"

using namespace polyopt;

namespace {
/// The ray from (x, y) on the first vertex plane toward the point (px, py) at distance d before
/// it, as direction cosines travelling into the lens (+z).
std::array<double, 4> ray_from(double x, double y, double px, double py, double d) {
  const double tx = (x - px) / d, ty = (y - py) / d, n = std::sqrt(1 + tx * tx + ty * ty);
  return {x, y, tx / n, ty / n};
}
std::array<double, 3> seen(const Scene& s, const std::array<double, 4>& r) {
  return s.radiance(r[0], r[1], r[2], r[3]);
}
}  // namespace

TEST_CASE("scene: the chart on the focused plane is the chart pattern at the point hit", "[render]") {
  const double focus = 2000, half_field = 0.36;
  const Scene s = builtin_scene(SceneKind::chart, focus, half_field, 50);
  REQUIRE(s.primitives.size() == 1);
  const double scale = focus * half_field;  // mm per chart unit
  for (const auto& c : {std::array<double, 2>{0.1, 0.05}, {0.55, 0.01}, {-0.7, 0.3}, {1.4, -0.9}, {0.31, 0.6}}) {
    // From two points of the lens: the same chart point, the same radiance.
    for (double x : {-5.0, 7.0}) {
      INFO("chart point " << c[0] << ", " << c[1] << " from x = " << x);
      CHECK(seen(s, ray_from(x, 2, c[0] * scale, c[1] * scale, focus)) == chart_pattern(c[0], c[1]));
    }
  }
  // At infinity the chart is a function of the direction alone.
  const Scene far = builtin_scene(SceneKind::chart, INFINITY, half_field, 50);
  // A ray travelling toward -x comes from the +x side: chart x = +0.45.
  const double t = 0.45 * half_field, n = std::sqrt(1 + t * t);
  CHECK(far.radiance(0, 0, -t / n, 0) == far.radiance(30, -20, -t / n, 0));
  CHECK(far.radiance(0, 0, -t / n, 0) == chart_pattern(0.45, 0));
  CHECK(chart_pattern(0.45, 0) != chart_pattern(0.2, 0));
}

TEST_CASE("scene: bokeh lights are discs of their colour, nearest first, black between", "[render]") {
  const double focus = 3000;
  const Scene s = builtin_scene(SceneKind::bokeh, focus, 0.4, 50);
  REQUIRE(s.primitives.size() == 27);
  for (const ScenePrimitive& p : s.primitives) {
    INFO("light at " << p.distance_mm << " mm, centre " << p.centre[0] << ", " << p.centre[1]);
    const double r = p.half_size[0], d = p.distance_mm;
    CHECK(seen(s, ray_from(1, -2, p.centre[0], p.centre[1], d)) == p.rgb);
    CHECK(seen(s, ray_from(1, -2, p.centre[0] + 0.99 * r, p.centre[1], d)) == p.rgb);
    // Just outside the disc: another light or black, not this one's edge.
    const auto beside = seen(s, ray_from(1, -2, p.centre[0] + 1.01 * r, p.centre[1], d));
    CHECK((beside != p.rgb || beside == std::array<double, 3>{0, 0, 0}));
  }
  CHECK(s.radiance(0, 0, 0.3, 0.3) == std::array<double, 3>{0, 0, 0});
}

TEST_CASE("scene: the nearest primitive wins; texture rows run top down", "[render]") {
  Scene s;
  ScenePrimitive back;
  back.distance_mm = 1000;
  back.half_size = {100, 50};
  back.pattern = Pattern::texture;
  back.texture = 0;
  back.rgb = {2, 2, 2};
  ScenePrimitive front;
  front.shape = ScenePrimitive::Shape::disc;
  front.distance_mm = 500;
  front.centre = {10, 10};
  front.half_size = {5, 5};
  front.rgb = {7, 0, 0};
  s.primitives = {back, front};
  sort_near_to_far(s);
  CHECK(s.primitives[0].distance_mm == 500);
  // A 2 x 2 texture: top left 1, top right 2, bottom left 3, bottom right 4 (grey levels / 10).
  Texture t;
  t.width = 2, t.height = 2;
  t.rgb = {0.1f, 0.1f, 0.1f, 0.2f, 0.2f, 0.2f, 0.3f, 0.3f, 0.3f, 0.4f, 0.4f, 0.4f};
  s.textures = {t};
  auto grey = [&](double px, double py) { return seen(s, ray_from(0, 0, px, py, 1000))[0]; };
  CHECK(grey(-50, 25) == Approx(0.2));  // top left, times the radiance 2
  CHECK(grey(50, 25) == Approx(0.4));
  CHECK(grey(-50, -25) == Approx(0.6));
  CHECK(grey(50, -25) == Approx(0.8));
  CHECK(grey(150, 0) == 0);  // past the plane's edge
  // The disc in front hides the plane: aimed at its centre on its own plane.
  CHECK(seen(s, ray_from(0, 0, 10, 10, 500)) == std::array<double, 3>{7, 0, 0});
  CHECK_THROWS_WITH(parse_scene("chrat", "--scene"), Catch::Contains("did you mean 'chart'"));
}
