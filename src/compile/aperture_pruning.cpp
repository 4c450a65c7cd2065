#include "compile/aperture_pruning.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include "compile/ray_set.h"
#include "compile/symmetric_form.h"

namespace polyopt {

SparsePoly truncate_terms(const SparsePoly& p, int degree) {
  SparsePoly out;
  out.num_vars = p.num_vars;
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    int d = 0;
    for (int v = 0; v < p.num_vars; ++v) d += p.term_exponents(t)[v];
    if (d > degree) continue;
    out.coefficients.push_back(p.coefficients[t]);
    out.exponents.insert(out.exponents.end(), p.term_exponents(t), p.term_exponents(t) + p.num_vars);
  }
  return out;
}

void prune_apertures(const Lens& lens, CompiledLens& compiled) {
  const ExactReference reference = exact_reference(lens, compiled);
  // The field's directions: those of the chief rays of a small standard set.
  RaySetOptions ro = ray_set_options_for(compiled, 1);
  const RaySet chiefs = standard_rays(lens, ro);
  std::set<std::pair<double, double>> directions;
  for (const RayIn& r : chiefs.rays) directions.insert({r.dx, r.dy});
  // Rays over the traced lens's first real surface, on a square grid within its rim.
  const std::size_t first = compiled.reverse ? 1 : 0;
  const double rim = reference.lens.surfaces.size() > first ? reference.lens.surfaces[first].semi_diameter : 0;
  std::set<int> first_blockers;
  constexpr int kGrid = 24;
  for (const auto& [dx, dy] : directions) {
    for (int i = -kGrid; i <= kGrid; ++i)
      for (int j = -kGrid; j <= kGrid; ++j) {
        RayIn ray;
        ray.x = rim * i / kGrid;
        ray.y = rim * j / kGrid;
        if (ray.x * ray.x + ray.y * ray.y > rim * rim) continue;
        ray.dx = dx;
        ray.dy = dy;
        ray.lambda_nm = compiled.wavelength_nm;
        if (compiled.reverse) {
          // Rays start on the sensor plane: spread them over the sensor instead.
          ray.x = 0.5 * lens.sensor_width_mm * i / kGrid;
          ray.y = 0.5 * lens.sensor_height_mm * j / kGrid;
        }
        const TraceResult r = trace_exact(reference.lens, ray, reference.options);
        if (r.reason == BlockReason::rim || r.reason == BlockReason::stop)
          first_blockers.insert(r.surface - static_cast<int>(first));
      }
  }
  std::vector<Aperture> kept;
  std::vector<RadialPair> kept_form;
  for (std::size_t i = 0; i < compiled.apertures.size(); ++i) {
    Aperture& a = compiled.apertures[i];
    if (!(a.stop || first_blockers.count(a.surface))) continue;
    kept.push_back(std::move(a));
    if (compiled.symmetric) kept_form.push_back(std::move(compiled.symmetric->apertures[i]));
  }
  compiled.apertures = std::move(kept);
  if (compiled.symmetric) compiled.symmetric->apertures = std::move(kept_form);
}

}  // namespace polyopt

namespace polyopt {

namespace {

/// The terms of `p` whose largest |term(point) * factor(point)| over the points reaches
/// `threshold`; the terms of degree <= `keep_degree` always stay.
SparsePoly keep_large_terms(const SparsePoly& p, const std::vector<std::array<double, 5>>& points,
                            const std::vector<double>& factor, double threshold, int keep_degree,
                            std::size_t& dropped) {
  SparsePoly kept;
  kept.num_vars = p.num_vars;
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    const std::uint8_t* e = p.term_exponents(t);
    int degree = 0;
    for (int v = 0; v < p.num_vars; ++v) degree += e[v];
    double largest = 0;
    for (std::size_t i = 0; i < points.size() && degree > keep_degree && largest < threshold; ++i) {
      double m = p.coefficients[t] * factor[i];
      for (int v = 0; v < p.num_vars; ++v)
        for (int k = 0; k < e[v]; ++k) m *= points[i][v];
      largest = std::max(largest, std::abs(m));
    }
    if (degree > keep_degree && largest < threshold) {
      ++dropped;
      continue;
    }
    kept.coefficients.push_back(p.coefficients[t]);
    kept.exponents.insert(kept.exponents.end(), e, e + p.num_vars);
  }
  return kept;
}

}  // namespace

std::size_t prune_terms(const Lens& lens, CompiledLens& compiled, double threshold_um) {
  const RaySet set = standard_rays(lens, ray_set_options_for(compiled, 2000));
  const double position = threshold_um * 1e-3, direction = threshold_um * 1e-6;
  std::size_t dropped = 0;
  // A rotationally symmetric lens is pruned in its symmetric form and written back, so that
  // the pruned polynomials keep the symmetry (and the fast kernels that rely on it). A term of
  // A in A (x, y) + B (dx, dy) contributes its value times |(x, y)|, a term of B times |(dx, dy)|.
  if (std::optional<SymmetricForm> form = compiled.symmetric) {
    std::vector<std::array<double, 5>> invariants;
    std::vector<double> one, radius, slope;
    for (const RayIn& r : set.rays) {
      invariants.push_back({r.x * r.x + r.y * r.y, r.dx * r.dx + r.dy * r.dy, r.x * r.dx + r.y * r.dy,
                            r.lambda_nm - compiled.wavelength_nm, 0.0});
      one.push_back(1.0);
      radius.push_back(std::hypot(r.x, r.y));
      slope.push_back(std::hypot(r.dx, r.dy));
    }
    auto prune_pair = [&](RadialPair& p, double threshold) {
      p.a = keep_large_terms(p.a, invariants, radius, threshold, 0, dropped);
      p.b = keep_large_terms(p.b, invariants, slope, threshold, 0, dropped);
    };
    prune_pair(form->position, position);
    prune_pair(form->direction, direction);
    form->transmittance = keep_large_terms(form->transmittance, invariants, one, direction, 0, dropped);
    for (RadialPair& a : form->apertures) prune_pair(a, position);
    expand_symmetric_form(*form, compiled);
    return dropped;
  }
  std::vector<std::array<double, 5>> points;
  std::vector<double> one;
  for (const RayIn& r : set.rays) {
    points.push_back({r.x, r.y, r.dx, r.dy, r.lambda_nm - compiled.wavelength_nm});
    one.push_back(1.0);
  }
  // Constant and linear terms carry the paraxial optics: never dropped.
  compiled.main[0] = keep_large_terms(compiled.main[0], points, one, position, 1, dropped);
  compiled.main[1] = keep_large_terms(compiled.main[1], points, one, position, 1, dropped);
  compiled.main[2] = keep_large_terms(compiled.main[2], points, one, direction, 1, dropped);
  compiled.main[3] = keep_large_terms(compiled.main[3], points, one, direction, 1, dropped);
  compiled.modulation = keep_large_terms(compiled.modulation, points, one, direction, 1, dropped);
  for (Aperture& a : compiled.apertures) {
    a.x = keep_large_terms(a.x, points, one, position, 1, dropped);
    a.y = keep_large_terms(a.y, points, one, position, 1, dropped);
  }
  return dropped;
}

}  // namespace polyopt
