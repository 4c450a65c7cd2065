// Validation on PoCL: the generated kernel against the exact tracer kernel, and the corpus
// regression over lenses/regression.json.
#include <catch2/catch.hpp>

#include <cmath>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "device/validate.h"

using namespace polyopt;

namespace {
OpenCLContext& device() {
  static OpenCLContext context("");
  return context;
}
std::string lens_path(const std::string& name) { return std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name; }
}  // namespace

TEST_CASE("the generated kernel agrees with the CPU evaluation of the same polynomials", "[pocl]") {
  const Lens lens = load_lens(lens_path("cooke_triplet.json"));
  CompileOptions o;
  o.degree = 7;
  const CompiledLens c = compile_lens(lens, o);
  RaySetOptions ro;
  ro.wavelength_nm = c.wavelength_nm;
  ro.target_rays = 1500;
  const RaySet set = standard_rays(lens, ro);
  REQUIRE(set.rays.size() > 500);
  const auto gpu = trace_polynomial_device(device(), c, set.rays, true);
  const BatchEvaluator batch(c);
  std::vector<TraceResult> cpu(set.rays.size());
  batch.evaluate(set.rays.data(), set.rays.size(), cpu.data());
  for (std::size_t i = 0; i < set.rays.size(); ++i) {
    const TraceResult reference = evaluate_compiled(c, set.rays[i]);
    INFO("ray " << i);
    REQUIRE(gpu[i].valid() == reference.valid());
    REQUIRE(cpu[i].valid() == reference.valid());
    if (!reference.valid()) continue;
    CHECK(std::abs(gpu[i].x - reference.x) < 1e-9);
    CHECK(std::abs(gpu[i].dy - reference.dy) < 1e-12);
    CHECK(std::abs(cpu[i].x - reference.x) < 1e-9);
    CHECK(std::abs(cpu[i].y - reference.y) < 1e-9);
    CHECK(std::abs(cpu[i].transmittance - reference.transmittance) < 1e-12);
  }
}

TEST_CASE("validation error falls with the degree", "[pocl]") {
  const Lens lens = load_lens(lens_path("double_gauss_50mm.json"));
  double previous = INFINITY;
  for (int d : {3, 5, 7, 9}) {
    ValidateOptions vo;
    vo.compile.degree = d;
    vo.rays = 1500;
    vo.double_precision = true;
    const ValidationReport r = validate_lens(lens, vo, device());
    CAPTURE(d, r.accuracy.inner.rms_position_um);
    CHECK(r.accuracy.inner.rms_position_um < 0.5 * previous);
    if (d >= 5) CHECK(r.accuracy.vignetting_agreement > 0.99);
    previous = r.accuracy.inner.rms_position_um;
  }
}

namespace {
/// One run of the corpus regression against its limits in lenses/regression.json: RMS over 0-80 %
/// and 80-100 % of the field, p99 over the whole field, direction and transmittance error,
/// vignetting agreement, and the ray count, which must not change (a ray set that silently
/// shrinks would make every error look smaller).
void check_run(const std::string& name, const std::string& kind, const nlohmann::json& limits, CompileOptions options,
               int rays) {
  const Lens lens = load_lens(lens_path(name));
  options.degree = limits.at("degree").get<int>();
  // The compile options a run may set (compile --prune-apertures, --aperture-degree, --fit-pupil-mm).
  options.prune_apertures = limits.value("prune_apertures", false);
  options.aperture_degree = limits.value("aperture_degree", 0);
  options.fit_pupil_mm = limits.value("fit_pupil_mm", NAN);
  options.fit_rim_stretch = limits.value("fit_rim_stretch", NAN);  // absent: auto, as on the command line
  ValidateOptions vo;
  vo.compile = options;
  vo.rays = rays;
  const ValidationReport r = validate_lens(lens, vo, device());
  INFO(name << ": " << kind << " of degree " << options.degree);
  const Accuracy& a = r.accuracy;
  CAPTURE(a.rays, a.inner.rms_position_um, a.zones[2].rms_position_um, a.all.p99_position_um, a.all.rms_direction,
          a.all.max_transmittance, a.vignetting_agreement);
  CHECK(r.fitted == options.fit);
  CHECK(a.both_valid > 0);
  CHECK(a.rays == limits.at("rays").get<std::size_t>());
  CHECK(a.inner.rms_position_um <= limits.at("max_rms_80_um").get<double>());
  CHECK(a.zones[2].rms_position_um <= limits.at("max_rms_100_um").get<double>());
  CHECK(a.all.p99_position_um <= limits.at("max_p99_um").get<double>());
  CHECK(a.all.rms_direction <= limits.at("max_rms_direction").get<double>());
  if (limits.contains("max_transmittance_error"))
    CHECK(a.all.max_transmittance <= limits.at("max_transmittance_error").get<double>());
  CHECK(a.vignetting_agreement >= limits.at("min_vignetting_agreement").get<double>());
}
}  // namespace

// The Taylor expansions at their configured degrees, and the spectral (--spectral) and reverse
// (--reverse) runs configured for some lenses, float kernel on PoCL, on the standard rays.
TEST_CASE("corpus regression: every lens within its limits at its configured degree", "[pocl][corpus]") {
  const auto config = nlohmann::json::parse(read_file(lens_path("regression.json")));
  const int rays = config.at("rays").get<int>();
  for (const auto& [name, entry] : config.at("lenses").items()) {
    if (entry.contains("degree")) check_run(name, "Taylor expansion", entry, CompileOptions{}, rays);
    if (entry.contains("spectral")) {
      CompileOptions o;
      o.spectral = true;
      check_run(name, "spectral Taylor expansion", entry.at("spectral"), o, rays);
    }
    if (entry.contains("reverse")) {
      CompileOptions o;
      o.reverse = true;
      check_run(name, "reverse Taylor expansion", entry.at("reverse"), o, rays);
    }
  }
}

// The fitted systems (compile --fit) at their configured degrees; none of the standard rays is a
// training ray.
TEST_CASE("corpus regression: every fitted lens within its limits", "[pocl][corpus][fit]") {
  const auto config = nlohmann::json::parse(read_file(lens_path("regression.json")));
  for (const auto& [name, entry] : config.at("lenses").items()) {
    if (!entry.contains("fit")) continue;
    CompileOptions o;
    o.fit = true;
    check_run(name, "fit", entry.at("fit"), o, config.at("rays").get<int>());
  }
}

TEST_CASE("the lanes kernels (interleaved and structure of arrays) give the one-ray kernel's results", "[pocl]") {
  // The same arithmetic on vectors: every ray bit for bit as trace_rays gives it, blocked rays
  // included, and the last, partial group of rays (traced one at a time) too.
  struct Case {
    const char* lens;
    int degree;
    bool spectral, fit, double_precision;
  };
  for (const Case& k :
       {Case{"double_gauss_50mm.json", 5, false, false, false}, Case{"double_gauss_50mm.json", 9, false, false, false},
        Case{"anamorphic.json", 5, false, false, false}, Case{"cooke_triplet.json", 7, true, false, true},
        Case{"tessar.json", 5, false, true, false}}) {
    INFO(k.lens << " degree " << k.degree << (k.spectral ? " spectral" : "") << (k.fit ? " fit" : "")
                << (k.double_precision ? " double" : " float"));
    const Lens lens = load_lens(lens_path(k.lens));
    CompileOptions o;
    o.degree = k.degree;
    o.spectral = k.spectral;
    o.fit = k.fit;
    const CompiledLens c = compile_lens(lens, o);
    std::vector<RayIn> rays = standard_rays(lens, ray_set_options_for(c, 1500)).rays;
    // Rays the kernel must block as well: not finite, or no direction.
    rays.push_back(RayIn{NAN, 0, 0, 0, c.wavelength_nm});
    rays.push_back(RayIn{0, 0, 1, 0.5, c.wavelength_nm});
    if (rays.size() % kKernelLanes == 0) rays.pop_back();
    REQUIRE(rays.size() % kKernelLanes != 0);
    const auto one = trace_polynomial_device(device(), c, rays, k.double_precision);
    const auto lanes =
        trace_polynomial_device(device(), c, rays, k.double_precision, nullptr, RayLayout::interleaved_lanes);
    const auto soa = trace_polynomial_device(device(), c, rays, k.double_precision, nullptr, RayLayout::soa);
    std::size_t passed = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
      INFO("ray " << i);
      for (const auto* other : {&lanes, &soa}) {
        const TraceResult& a = one[i];
        const TraceResult& b = (*other)[i];
        REQUIRE(a.valid() == b.valid());
        if (!a.valid()) continue;
        CHECK(a.x == b.x);
        CHECK(a.y == b.y);
        CHECK(a.dx == b.dx);
        CHECK(a.dy == b.dy);
        CHECK(a.transmittance == b.transmittance);
      }
      passed += one[i].valid();
    }
    CHECK(!one[rays.size() - 1].valid());
    CHECK(passed > rays.size() / 3);
  }
}
