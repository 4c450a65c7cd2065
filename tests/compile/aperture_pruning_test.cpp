// Fewer and cheaper aperture tests for the same vignetting: prune_apertures drops the rims that
// never block first, aperture_degree truncates the rim polynomials; both are measured against
// the full compile and the exact tracer over the standard ray set.
#include "compile/aperture_pruning.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "compile/compiler.h"
#include "compile/prescription.h"
#include "compile/ray_set.h"

using namespace polyopt;

namespace {

Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }

struct Traced {
  RaySet set;
  std::vector<TraceResult> exact, compiled;
};

/// The standard rays of `compiled` through the exact tracer and through the polynomials.
Traced trace_standard(const Lens& lens, const CompiledLens& compiled, int rays = 4000) {
  Traced t;
  t.set = standard_rays(lens, ray_set_options_for(compiled, rays));
  const ExactReference ref = exact_reference(lens, compiled);
  for (const RayIn& r : t.set.rays) {
    t.exact.push_back(trace_exact(ref.lens, r, ref.options));
    t.compiled.push_back(evaluate_compiled(compiled, r));
  }
  return t;
}

int total_degree(const SparsePoly& p, std::size_t t) {
  int d = 0;
  for (int v = 0; v < p.num_vars; ++v) d += p.term_exponents(t)[v];
  return d;
}

}  // namespace

TEST_CASE("prune_apertures keeps the stop and the rims that block first, and the same vignetting",
          "[compile][aperture_pruning]") {
  for (const char* name : {"double_gauss_50mm.json", "cooke_triplet.json"}) {
    INFO(name);
    const Lens lens = lens_file(name);
    CompileOptions o;
    o.degree = 5;
    const CompiledLens full = compile_lens(lens, o);
    o.prune_apertures = true;
    const CompiledLens pruned = compile_lens(lens, o);
    CAPTURE(full.apertures.size(), pruned.apertures.size());
    // Some rims never decide a ray; the stop is always kept.
    CHECK(pruned.apertures.size() < full.apertures.size());
    int stops = 0;
    for (const Aperture& a : pruned.apertures) stops += a.stop;
    CHECK(stops == 1);
    // What is kept is kept unchanged: the same surface's polynomials as in the full compile.
    for (const Aperture& a : pruned.apertures) {
      const Aperture* same = nullptr;
      for (const Aperture& b : full.apertures)
        if (b.surface == a.surface) same = &b;
      REQUIRE(same != nullptr);
      CHECK(a.x == same->x);
      CHECK(a.y == same->y);
      CHECK(a.radius == same->radius);
    }
    CHECK(pruned.main == full.main);
    // Over the standard rays (the field through the whole pupil, not the grid the pruning
    // sampled) the pruned lens passes and blocks what the full one does: a dropped rim only ever
    // blocked rays that another aperture blocks too.
    const Traced a = trace_standard(lens, full), b = trace_standard(lens, pruned);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < a.compiled.size(); ++i) differ += a.compiled[i].valid() != b.compiled[i].valid();
    CAPTURE(differ, a.compiled.size());
    CHECK(differ <= a.compiled.size() / 1000);
    const Accuracy full_acc = compare_results(a.exact, a.compiled, a.set.field);
    const Accuracy pruned_acc = compare_results(b.exact, b.compiled, b.set.field);
    CAPTURE(full_acc.vignetting_agreement, pruned_acc.vignetting_agreement);
    CHECK(pruned_acc.vignetting_agreement >= full_acc.vignetting_agreement - 1e-3);
  }
}

TEST_CASE("aperture_degree truncates the rim polynomials to that degree and keeps the vignetting close",
          "[compile][aperture_pruning]") {
  const Lens lens = lens_file("double_gauss_50mm.json");
  CompileOptions o;
  o.degree = 7;
  const CompiledLens full = compile_lens(lens, o);
  std::vector<double> agreement;
  for (int degree : {3, 5}) {
    CAPTURE(degree);
    o.aperture_degree = degree;
    const CompiledLens low = compile_lens(lens, o);
    REQUIRE(low.apertures.size() == full.apertures.size());
    // The ray map and transmittance keep the full degree.
    CHECK(low.main == full.main);
    CHECK(low.modulation == full.modulation);
    CHECK(low.degree == 7);
    // Each aperture polynomial is the full one's terms of degree <= aperture_degree, none dropped
    // besides those.
    for (std::size_t k = 0; k < low.apertures.size(); ++k) {
      for (const auto& [lo, hi] : {std::make_pair(&low.apertures[k].x, &full.apertures[k].x),
                                   std::make_pair(&low.apertures[k].y, &full.apertures[k].y)}) {
        std::size_t expected = 0;
        for (std::size_t t = 0; t < hi->num_terms(); ++t) expected += total_degree(*hi, t) <= degree;
        CHECK(lo->num_terms() == expected);
        CHECK(lo->num_terms() < hi->num_terms());
        for (std::size_t t = 0; t < lo->num_terms(); ++t) CHECK(total_degree(*lo, t) <= degree);
      }
      // Truncation is exact on the axis ray and for the linear part: at a small ray the two agree
      // to the first term left out, of degree > aperture_degree.
      const double ray[5] = {1e-3, -2e-3, 1e-4, 2e-4, 0};
      CHECK(std::abs(low.apertures[k].x.evaluate(ray) - full.apertures[k].x.evaluate(ray)) < 1e-12);
    }
    // Still close: the image is the full compile's, and the vignetting against the exact
    // tracer approaches the full degree's as the aperture degree grows.
    const Traced a = trace_standard(lens, full), b = trace_standard(lens, low);
    const Accuracy full_acc = compare_results(a.exact, a.compiled, a.set.field);
    const Accuracy low_acc = compare_results(b.exact, b.compiled, b.set.field);
    CAPTURE(full_acc.vignetting_agreement, low_acc.vignetting_agreement);
    CHECK(low_acc.all.rms_position_um == Approx(full_acc.all.rms_position_um).epsilon(0.05));
    agreement.push_back(low_acc.vignetting_agreement);
    if (degree == 5)
      CHECK(low_acc.vignetting_agreement >= full_acc.vignetting_agreement - 0.005);
    else
      CHECK(low_acc.vignetting_agreement > 0.95);
  }
  CHECK(agreement[0] < agreement[1]);
}
