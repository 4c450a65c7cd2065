// The render kernel on PoCL against the CPU reference renderer: the same lens, scene, options and
// seed draw the same sensor and stop points, so in double the two pictures are the same up to
// the Newton tolerance (1e-8 mm), and in float up to the samples that float rounding moves
// across an edge of the scene.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "base/error.h"
#include "compile/compiler.h"
#include "compile/prescription.h"
#include "compile/sampling.h"
#include "render/device_renderer.h"
#include "render/image.h"
#include "render/renderer.h"

using namespace polyopt;

namespace {
OpenCLContext& device() {
  static OpenCLContext context("");
  return context;
}
Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }
}  // namespace

TEST_CASE("render on the device: the kernel makes the CPU reference's picture", "[pocl][render]") {
  const Lens lens = lens_file("cooke_triplet.json");
  CompileOptions co;
  co.degree = 5;
  const CompiledLens forward = compile_lens(lens, co);
  co.reverse = true;
  const CompiledLens reverse = compile_lens(lens, co);
  struct Case {
    const char* name;
    const CompiledLens* compiled;
    SceneKind scene;
    double fstop_factor;
    bool double_precision;
    double min_psnr_db;
  };
  // Double: the same samples through two implementations of one Newton solver (the library's
  // ApertureSampler and the emitted lens_sample_aperture) differ by their tolerance, 1e-8 mm;
  // a sample that close to an edge of the chart is one in ~1e7, so the pictures agree to the
  // weights' rounding: far above 100 dB. Float: the residual tolerance is 2e-5 mm and the
  // arithmetic 6e-8 relative; a sample within that of an edge of the chart changes its pixel by
  // up to the chart's contrast over spp, which a few hundred samples in ~10^4 keep above 40 dB,
  // the target the issue sets for polynomial against exact.
  for (const Case& k : {Case{"chart, double", &forward, SceneKind::chart, 1, true, 100},
                        Case{"chart stopped down, double", &forward, SceneKind::chart, 2, true, 100},
                        Case{"bokeh, double", &forward, SceneKind::bokeh, 1, true, 100},
                        Case{"chart, reverse lens, double", &reverse, SceneKind::chart, 1, true, 100},
                        Case{"chart, float", &forward, SceneKind::chart, 1, false, 40}}) {
    const CompiledLens& c = *k.compiled;
    RenderOptions o;
    o.width = 36;
    o.spp = 4;
    o.seed = 3;
    o.scene = k.scene;
    o.double_precision = k.double_precision;
    o.stop_scale = stop_scale_for_fstop(c, k.fstop_factor * c.paraxial.y.f_number, "test");
    RenderStats cpu_stats, device_stats;
    const Image cpu = render(lens, c, o, &cpu_stats);
    const Image gpu = render_device(device(), lens, c, o, &device_stats);
    const ImageDifference d = compare_images(cpu, gpu);
    INFO(k.name << ": rms " << d.rms << ", peak " << d.peak << ", PSNR " << d.psnr_db << " dB; samples with weight "
                << cpu_stats.valid << " CPU, " << device_stats.valid << " device of " << device_stats.samples
                << "; Newton steps " << cpu_stats.mean_iterations << " CPU, " << device_stats.mean_iterations
                << " device");
    REQUIRE(gpu.width == cpu.width);
    REQUIRE(gpu.height == cpu.height);
    CHECK(device_stats.samples == cpu_stats.samples);
    CHECK(d.peak > 0.1);  // something is lit
    CHECK(d.psnr_db >= k.min_psnr_db);
    if (k.double_precision) {
      CHECK(device_stats.valid == cpu_stats.valid);
    } else {
      CHECK(std::abs(double(device_stats.valid) / cpu_stats.valid - 1) < 0.01);
    }
    CHECK(device_stats.mean_iterations > 0);
  }
}

TEST_CASE("render on the device: a spectral lens, blocks of pixels, and what it refuses", "[pocl][render]") {
  const Lens lens = lens_file("cooke_triplet.json");
  CompileOptions co;
  co.degree = 4;
  co.spectral = true;
  const CompiledLens c = compile_lens(lens, co);
  RenderOptions o;
  // About 2^18 samples per launch: 20 x 13 pixels at 600 samples and 3 wavelengths take 2.
  o.width = 20;
  o.spp = 600;
  o.double_precision = true;
  RenderStats s;
  int launches = 0;
  const Image gpu = render_device(device(), lens, c, o, &s, [&](double) { ++launches; });
  CHECK(launches >= 2);
  CHECK(s.samples == 20u * 13 * 600 * 3);
  // The spectral path against the CPU at few samples (the CPU is ~100 times slower).
  RenderOptions small = o;
  small.spp = 2;
  const Image a = render(lens, c, small), b = render_device(device(), lens, c, small);
  CHECK(compare_images(a, b).psnr_db >= 100);
  // Every pixel of the big render was written (a missed block would stay black while the
  // chart is lit everywhere).
  for (int y = 0; y < gpu.height; ++y)
    for (int x = 0; x < gpu.width; ++x) {
      INFO("pixel " << x << ", " << y);
      CHECK(gpu.at(x, y)[0] + gpu.at(x, y)[1] + gpu.at(x, y)[2] > 0);
    }
  o.exact = true;
  CHECK_THROWS_WITH(render_device(device(), lens, c, o), Catch::Contains("--exact") && Catch::Contains("CPU"));
}

TEST_CASE("render: a point light (light-traced) carries the flux of a disc light (camera-traced)", "[pocl][render]") {
  const Lens lens = lens_file("cooke_triplet.json");
  const CompiledLens c = compile_lens(lens);
  // A disc of radiance L and radius r, and a point of intensity L pi r^2 at its centre, 5 m
  // away: the same flux into the lens up to the falloff across the disc's +-2.3 degrees (well
  // under 1 %), the camera-traced disc within its sampling noise (~1.5 %: some 5000 samples hit
  // its image). The disc's image lies inside the picture (half field 0.18 x 0.12).
  const double distance = 5000, radius = 200, radiance = 2;
  Scene disc, point;
  ScenePrimitive d;
  d.shape = ScenePrimitive::Shape::disc;
  d.distance_mm = distance;
  d.centre = {150, -100};
  d.half_size = {radius, radius};
  d.rgb = {radiance, radiance, radiance};
  disc.primitives = {d};
  ScenePrimitive p = d;
  p.shape = ScenePrimitive::Shape::point;
  p.rgb = {radiance * M_PI * radius * radius, radiance * M_PI * radius * radius, radiance * M_PI * radius * radius};
  point.primitives = {p};
  RenderOptions o;
  o.width = 24;
  o.spp = 256;
  o.scene_file = &disc;
  const Image a = render_device(device(), lens, c, o);
  o.scene_file = &point;
  const Image b = render_device(device(), lens, c, o);
  o.spp = 4;
  const Image b_cpu = render(lens, c, o);
  double flux_a = 0, flux_b = 0, xa = 0, ya = 0, xb = 0, yb = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const double ga = a.at(x, y)[1], gb = b.at(x, y)[1];  // green
      flux_a += ga, flux_b += gb;
      xa += x * ga, ya += y * ga;
      xb += x * gb, yb += y * gb;
    }
  INFO("flux disc " << flux_a << ", point " << flux_b << "; centroid disc (" << xa / flux_a << ", " << ya / flux_a
                    << "), point (" << xb / flux_b << ", " << yb / flux_b << ")");
  REQUIRE(flux_a > 0);
  CHECK(std::abs(flux_b / flux_a - 1) < 0.05);
  CHECK(std::hypot(xa / flux_a - xb / flux_b, ya / flux_a - yb / flux_b) < 0.5);  // pixels
  // Upright: the light is right of the axis and below it (+x right, -y down).
  CHECK(xb / flux_b > 0.5 * b.width);
  CHECK(yb / flux_b > 0.5 * b.height);
  // The CPU render at fewer samples splats fewer light samples, but the same flux.
  double flux_cpu = 0;
  for (float v : b_cpu.rgb) flux_cpu += double(v);
  CHECK(std::abs(flux_cpu / 3 / flux_b - 1) < 0.05);
  // The light samples run on all threads and are splatted in sample order: one, two or three
  // threads make the same picture, to the bit.
  auto lights_on = [&](int threads) {
    RenderOptions t = o;
    t.threads = threads;
    const RenderPlan plan = plan_render(lens, c, t);
    Image lights;
    lights.width = plan.width;
    lights.height = plan.height;
    lights.rgb.assign(3 * static_cast<std::size_t>(plan.width) * plan.height, 0.f);
    add_point_lights(lights, plan, lens, c, t);
    return lights.rgb;
  };
  const std::vector<float> one = lights_on(1);
  CHECK(lights_on(2) == one);
  CHECK(lights_on(3) == one);
  double flux_one = 0;
  for (float v : one) flux_one += double(v);
  CHECK(std::abs(flux_one / 3 / flux_b - 1) < 0.05);
  // A plane in front hides it.
  ScenePrimitive wall;
  wall.distance_mm = 1000;
  wall.half_size = {5000, 5000};
  wall.rgb = {0, 0, 0};
  point.primitives = {wall, p};
  const Image hidden = render_device(device(), lens, c, o);
  double flux_hidden = 0;
  for (float v : hidden.rgb) flux_hidden += double(v);
  CHECK(flux_hidden == 0);
}
