// Tiny renders through the polynomials against the same renders through the
// exact aiming: the compiled lens makes the same picture (PSNR), wide open and
// stopped down, chart and bokeh.
#include <catch2/catch.hpp>

#include <cmath>

#include "base/error.h"
#include "compile/compiler.h"
#include "compile/prescription.h"
#include "compile/sampling.h"
#include "render/image.h"
#include "render/renderer.h"

using namespace polyopt;

namespace {
Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }
}  // namespace

TEST_CASE("render: polynomial and exact renders of a tiny image agree to 40 dB", "[render]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions co;
  co.degree = 11;
  const CompiledLens c = compile_lens(lens, co);
  struct Case {
    SceneKind scene;
    double fstop_factor;
  };
  for (const Case& k : {Case{SceneKind::chart, 1}, Case{SceneKind::chart, 2}, Case{SceneKind::bokeh, 1}}) {
    RenderOptions o;
    o.width = 48;
    o.spp = 4;
    o.scene = k.scene;
    o.stop_scale = stop_scale_for_fstop(c, k.fstop_factor * c.paraxial.y.f_number, "test");
    RenderStats poly_stats, exact_stats;
    const Image poly = render(lens, c, o, &poly_stats);
    o.exact = true;
    const Image exact = render(lens, c, o, &exact_stats);
    const ImageDifference d = compare_images(exact, poly);
    INFO("scene " << static_cast<int>(k.scene) << ", f-number x" << k.fstop_factor << ": rms " << d.rms << ", peak "
                  << d.peak << ", PSNR " << d.psnr_db << " dB; samples with weight " << poly_stats.valid << " poly, "
                  << exact_stats.valid << " exact");
    CHECK(poly.width == 48);
    CHECK(poly.height == 32);  // the sensor's 3:2
    CHECK(d.peak > 0.1);       // something is lit
    CHECK(d.psnr_db >= 40);
    CHECK(std::abs(double(poly_stats.valid) / exact_stats.valid - 1) < 0.01);
  }
}

TEST_CASE(
    "render: the picture does not depend on the number of threads; bad "
    "options are errors",
    "[render]") {
  const Lens lens = lens_file("cooke_triplet.json");
  const CompiledLens c = compile_lens(lens);
  RenderOptions o;
  o.width = 20;
  o.spp = 2;
  o.threads = 1;
  const Image one = render(lens, c, o);
  o.threads = 3;
  const Image three = render(lens, c, o);
  CHECK(one.rgb == three.rgb);
  o.spp = 0;
  CHECK_THROWS_WITH(render(lens, c, o), Catch::Contains("--spp") && Catch::Contains("0"));
  o.spp = 1;
  o.width = -3;
  CHECK_THROWS_WITH(render(lens, c, o), Catch::Contains("--width") && Catch::Contains("-3"));
}
