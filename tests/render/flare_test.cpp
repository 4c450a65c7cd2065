// The flare pass (render/flare.h): the ghosts of point lights through each ghost's polynomials
// against the same pass through the exact tracer along each ghost's path, and the flux each
// ghost carries against its compiled on-axis intensity.
#include "render/flare.h"

#include <catch2/catch.hpp>

#include <cmath>

#include "compile/compiler.h"
#include "compile/prescription.h"
#include "render/scene.h"

using namespace polyopt;

namespace {

Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }

Image black(const RenderPlan& plan) {
  Image image;
  image.width = plan.width;
  image.height = plan.height;
  image.rgb.assign(3 * static_cast<std::size_t>(plan.width) * plan.height, 0.f);
  return image;
}

}  // namespace

TEST_CASE("flare: the ghosts through the polynomials match the exact ghosts of the Cooke triplet", "[render][flare]") {
  const Lens lens = lens_file("cooke_triplet.json");
  CompileOptions co;
  co.degree = 7;
  CompiledLens c = compile_lens(lens, co);
  c.ghosts = compile_ghosts(lens, co);
  RenderOptions o;
  o.width = 120;
  o.scene = SceneKind::flare;
  const RenderPlan plan = plan_render(lens, c, o);
  FlareOptions flare;
  flare.grid = 96;
  Image poly = black(plan), exact = black(plan);
  FlareStats poly_stats, exact_stats;
  add_ghosts(poly, plan, lens, c, o, flare, &poly_stats);
  o.exact = true;
  add_ghosts(exact, plan, lens, c, o, flare, &exact_stats);
  const ImageDifference d = compare_images(exact, poly);
  INFO("rms " << d.rms << ", peak " << d.peak << ", PSNR " << d.psnr_db << " dB");
  CHECK(d.peak > 0);
  CHECK(d.psnr_db >= 30);
  WARN("flare PSNR " << d.psnr_db << " dB");
  // The same rays were traced, and each ghost carried about the same flux both ways.
  CHECK(poly_stats.rays == exact_stats.rays);
  REQUIRE(poly_stats.flux.size() == 2);
  for (std::size_t k = 0; k < 2; ++k)
    for (std::size_t g = 0; g < c.ghosts.size(); ++g) {
      INFO("light " << k << ", ghost [" << c.ghosts[g].path.first << ", " << c.ghosts[g].path.second << "]");
      CHECK(poly_stats.flux[k][0][g] == Approx(exact_stats.flux[k][0][g]).epsilon(0.05).margin(1e-3));
    }
}

TEST_CASE("flare: a pencil on the axis carries each ghost's on-axis intensity, all of it into the picture",
          "[render][flare]") {
  const Lens lens = lens_file("cooke_triplet.json");
  CompileOptions co;
  co.degree = 5;
  CompiledLens c = compile_lens(lens, co);
  c.ghosts = compile_ghosts(lens, co);
  REQUIRE(c.ghosts.size() == 15);
  // One point light on the axis, far away, of irradiance 1 at the lens.
  Scene scene;
  ScenePrimitive light;
  light.shape = ScenePrimitive::Shape::point;
  light.distance_mm = 1e6;
  light.rgb = {1e12, 1e12, 1e12};
  scene.primitives.push_back(light);
  RenderOptions o;
  o.width = 360;
  o.scene_file = &scene;
  const RenderPlan plan = plan_render(lens, c, o);
  FlareOptions flare;
  flare.grid = 32;
  flare.entrance_radius_mm = 0.25;  // a pencil about the axis ray: the transmittance is the axis ray's
  Image image = black(plan);
  FlareStats stats;
  add_ghosts(image, plan, lens, c, o, flare, &stats);
  CHECK(stats.entrance_area_mm2 == Approx(M_PI * 0.25 * 0.25).epsilon(0.1));
  CHECK(stats.cells > 0);
  double total = 0;
  for (std::size_t g = 0; g < c.ghosts.size(); ++g) {
    INFO("ghost [" << c.ghosts[g].path.first << ", " << c.ghosts[g].path.second << "]");
    // Every cell inside the disc passes on the axis: flux = intensity x area x irradiance (the
    // stats are per unit source strength: times the light's 10^12 W/sr over (10^6 mm)^2).
    const double flux = stats.flux[0][0][g] * 1e12;
    CHECK(flux == Approx(c.ghosts[g].intensity * stats.entrance_area_mm2).epsilon(1e-3));
    total += flux;
  }
  // The picture holds the sum of the ghosts' fluxes: irradiance / norm times the pixel area.
  double sum = 0;
  for (std::size_t i = 0; i < image.rgb.size(); i += 3) sum += static_cast<double>(image.rgb[i]);
  const double pixel_area = plan.sensor_width_mm / plan.width * plan.sensor_height_mm / plan.height;
  CHECK(total > 0);
  CHECK(sum * pixel_area / plan.norm == Approx(total).epsilon(1e-4));
}

TEST_CASE("flare: no point lights or no ghosts add nothing; a reverse compile is refused", "[render][flare]") {
  const Lens lens = lens_file("cooke_triplet.json");
  CompileOptions co;
  co.degree = 3;
  CompiledLens c = compile_lens(lens, co);
  RenderOptions o;
  o.width = 30;
  o.scene = SceneKind::flare;
  const RenderPlan plan = plan_render(lens, c, o);
  Image image = black(plan);
  add_ghosts(image, plan, lens, c, o);  // no ghosts compiled
  o.scene = SceneKind::chart;
  c.ghosts = compile_ghosts(lens, co);
  add_ghosts(image, plan_render(lens, c, o), lens, c, o);  // no point lights
  for (float v : image.rgb) CHECK(v == 0.f);
  add_ghosts(image, plan, lens, c, o);
  double sum = 0;
  for (float v : image.rgb) sum += static_cast<double>(v);
  CHECK(sum > 0);
  CompiledLens reverse = c;
  reverse.reverse = true;
  CHECK_THROWS_WITH(add_ghosts(image, plan, lens, reverse, o),
                    "--scene: ghosts are traced object -> image: they need a forward compile");
}
