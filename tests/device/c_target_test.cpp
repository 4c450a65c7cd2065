// The C target run on this machine (device/c_target.h) against the CPU evaluator, which
// interprets the same evaluation plan: in double they agree to round-off, in float within float
// rounding, ray for ray, on the standard rays.
#include "device/c_target.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include "base/error.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "compile/ray_set.h"
#include "compile/sampling.h"

namespace polyopt {
namespace {

Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }

struct Agreement {
  std::size_t rays = 0, both_valid = 0, validity_differs = 0;
  double max_position_mm = 0, max_direction = 0, max_transmittance = 0;
};

Agreement compare(const std::vector<TraceResult>& got, const std::vector<TraceResult>& ref) {
  Agreement a;
  a.rays = ref.size();
  for (std::size_t i = 0; i < ref.size(); ++i) {
    if (got[i].valid() != ref[i].valid()) ++a.validity_differs;
    if (!got[i].valid() || !ref[i].valid()) continue;
    ++a.both_valid;
    a.max_position_mm = std::max({a.max_position_mm, std::fabs(got[i].x - ref[i].x), std::fabs(got[i].y - ref[i].y)});
    a.max_direction = std::max({a.max_direction, std::fabs(got[i].dx - ref[i].dx), std::fabs(got[i].dy - ref[i].dy)});
    a.max_transmittance = std::max(a.max_transmittance, std::fabs(got[i].transmittance - ref[i].transmittance));
  }
  return a;
}

}  // namespace

TEST_CASE("c target: compiled by the system C compiler, it agrees with the CPU evaluator", "[targets][cc]") {
  struct Case {
    const char* lens;
    bool spectral, reverse;
    int degree;
    bool obscured = false;  ///< discs on the stop and the first face
  };
  // Symmetric (the invariants' plan), cylindrical (the general plan), spectral, reverse, and
  // central obscurations (the inner aperture test).
  for (const Case& k : {Case{"double_gauss_50mm.json", false, false, 7}, Case{"anamorphic.json", false, false, 5},
                        Case{"cooke_triplet.json", true, false, 5}, Case{"tessar.json", false, true, 5},
                        Case{"double_gauss_50mm.json", false, false, 5, true}}) {
    Lens lens = lens_file(k.lens);
    if (k.obscured) {
      for (Surface& s : lens.surfaces)
        if (s.stop) s.obscuration = 0.4 * s.semi_diameter;
      lens.surfaces[0].obscuration = 3;
    }
    CompileOptions o;
    o.degree = k.degree;
    o.spectral = k.spectral;
    o.reverse = k.reverse;
    const CompiledLens c = compile_lens(lens, o);
    const RaySet set = standard_rays(lens, ray_set_options_for(c, 2000));
    std::vector<RayIn> rays = set.rays;
    // Rays that must be blocked whatever the lens: not finite, or no ray at all.
    rays.push_back(RayIn{NAN, 0, 0, 0, 550});
    rays.push_back(RayIn{0, 0, 0.8, 0.7, 550});
    std::vector<TraceResult> ref(rays.size());
    BatchEvaluator(c).evaluate(rays.data(), rays.size(), ref.data());

    for (bool double_precision : {true, false}) {
      CTargetOptions to;
      to.double_precision = double_precision;
      to.flags = "-O2";
      const CTargetLibrary library(c, to);
      const std::vector<TraceResult> got = library.trace(rays);
      const Agreement a = compare(got, ref);
      INFO(k.lens << (k.spectral ? " spectral" : "") << (k.reverse ? " reverse" : "") << (k.obscured ? " obscured" : "")
                  << ", " << (double_precision ? "double" : "float") << ": " << a.rays << " rays, " << a.both_valid
                  << " valid in both, validity differs for " << a.validity_differs << ", max position "
                  << a.max_position_mm << " mm, direction " << a.max_direction << ", transmittance "
                  << a.max_transmittance);
      CHECK(a.both_valid > a.rays / 4);
      CHECK_FALSE(got[rays.size() - 1].valid());
      CHECK_FALSE(got[rays.size() - 2].valid());
      if (double_precision) {
        // The same plan in the same arithmetic: only the order of the additions differs.
        CHECK(a.validity_differs == 0);
        CHECK(a.max_position_mm < 1e-11);
        CHECK(a.max_direction < 1e-13);
        CHECK(a.max_transmittance < 1e-13);
      } else {
        // Float: 2^-24 relative on sums of terms of order 10 mm (measured: at most 4 nm, 6e-8 in
        // direction, 2e-7 in transmittance); a ray within rounding of a rim may fall either side.
        CHECK(a.validity_differs <= a.rays / 1000);
        CHECK(a.max_position_mm < 2e-5);
        CHECK(a.max_direction < 5e-7);
        CHECK(a.max_transmittance < 1e-6);
      }
    }
  }
}

// Aperture sampling reaches the C target through the same spelling table: the generated
// PREFIX_sample_rays, in double, finds the rays and weights the library's ApertureSampler finds,
// for a Taylor system and for a fit in its pupil and angle variables.
TEST_CASE("c target: PREFIX_sample_rays agrees with the library's aperture sampling", "[targets][cc][sampling]") {
  for (bool fit : {false, true}) {
    const Lens lens = lens_file(fit ? "wide_angle_28mm.json" : "double_gauss_50mm.json");
    CompileOptions o;
    o.degree = fit ? 7 : 5;
    o.fit = fit;
    o.train_rays = 4000;
    const CompiledLens c = compile_lens(lens, o);
    REQUIRE(c.input.pupil_angle == fit);
    CTargetOptions to;
    to.double_precision = true;
    to.flags = "-O1";
    const CTargetLibrary library(c, to);
    REQUIRE(library.has_sampling());
    const ApertureSampler sampler(c);
    std::vector<double> points, out;
    for (double sx : {0.0, 6.0, 12.0})
      for (double sy : {0.0, -5.0})
        for (double u : {0.0, 0.5, -0.95})
          for (double v : {0.0, 0.3}) points.insert(points.end(), {sx, sy, u, v, c.wavelength_nm});
    const int n = static_cast<int>(points.size() / 5);
    out.resize(7 * static_cast<std::size_t>(n));
    for (double stop_scale : {1.0, 0.5}) {
      library.sample_rays_raw(points.data(), out.data(), n, stop_scale);
      int converged = 0;
      for (int i = 0; i < n; ++i) {
        const double* p = &points[5 * static_cast<std::size_t>(i)];
        const double* got = &out[7 * static_cast<std::size_t>(i)];
        const double sensor[2] = {p[0], p[1]}, stop[2] = {p[2], p[3]};
        const ApertureSample ref = sampler.sample(sensor, stop, p[4], stop_scale);
        INFO((fit ? "fit" : "taylor") << ", point " << i << " (" << p[0] << ", " << p[1] << "; " << p[2] << ", " << p[3]
                                      << "), stop scale " << stop_scale << ": status " << got[5]);
        CHECK((got[5] == 0) == ref.valid);
        if (got[5] != 0 || !ref.valid) continue;
        ++converged;
        for (int k = 0; k < 4; ++k) CHECK(got[k] == Approx(ref.ray[k]).margin(1e-7));
        CHECK(got[4] == Approx(ref.weight).epsilon(1e-6));
      }
      CHECK(converged > n / 3);
    }
  }
}

TEST_CASE("c target: a compiler error is an Error with the command and its output", "[targets][cc]") {
  const CompiledLens c = compile_lens(lens_file("singlet.json"), CompileOptions{});
  CTargetOptions to;
  to.flags = "-DPOLYOPT_LENS_REAL=no_such_type";
  try {
    const CTargetLibrary library(c, to);
    FAIL("compiled");
  } catch (const Error& e) {
    const std::string what = e.what();
    CHECK(what.rfind("C target: '", 0) == 0);
    CHECK(what.find("-DPOLYOPT_LENS_REAL=no_such_type") != std::string::npos);
    CHECK(what.find("no_such_type") != what.rfind("no_such_type"));  // the compiler's message too
  }
}

}  // namespace polyopt
