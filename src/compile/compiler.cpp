#include "compile/compiler.h"

#include <fmt/format.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>

#include "base/binomial.h"
#include "base/error.h"
#include "base/numbers.h"
#include "compile/aperture_pruning.h"
#include "compile/fit.h"
#include "compile/prescription.h"
#include "optics/lens_trace.h"
#include "optics/paraxial.h"

namespace polyopt {

std::string InputDomain::describe(int num_vars) const {
  static const char* const kNames[5] = {"x", "y", "dx", "dy", "lambda - lambda0"};
  std::string text;
  for (int v = 0; v < num_vars && v < 5; ++v)
    text += fmt::format("{}{} in [{:.9g}, {:.9g}]", v ? ", " : "", kNames[v], lo[v], hi[v]);
  return text;
}

std::size_t aperture_terms(const CompiledLens& c) {
  std::size_t n = 0;
  for (const Aperture& a : c.apertures) n += a.x.num_terms() + a.y.num_terms();
  return n;
}

std::size_t total_terms(const CompiledLens& c) {
  std::size_t n = c.modulation.num_terms() + aperture_terms(c);
  for (const SparsePoly& p : c.main) n += p.num_terms();
  return n;
}

std::vector<CompiledGhost> compile_ghosts(const Lens& lens, const CompileOptions& options, double min_intensity,
                                          int max_ghosts) {
  if (options.reverse) throw Error("--ghosts", "ghosts are compiled object -> image only, not with --reverse");
  std::vector<CompiledGhost> ghosts;
  for (const GhostPath& path : ghost_paths(lens)) {
    CompiledGhost g;
    g.path = path;
    g.system = compile_lens(ghost_lens(lens, path), options);
    const double axis[5] = {0, 0, 0, 0, 0};
    g.intensity = g.system.modulation.evaluate(axis);
    if (g.intensity >= min_intensity) ghosts.push_back(std::move(g));
  }
  if (max_ghosts > 0 && ghosts.size() > static_cast<std::size_t>(max_ghosts)) {
    std::vector<CompiledGhost> brightest = std::move(ghosts);
    std::stable_sort(brightest.begin(), brightest.end(),
                     [](const CompiledGhost& a, const CompiledGhost& b) { return a.intensity > b.intensity; });
    brightest.resize(static_cast<std::size_t>(max_ghosts));
    std::stable_sort(brightest.begin(), brightest.end(), [](const CompiledGhost& a, const CompiledGhost& b) {
      return std::pair(a.path.first, a.path.second) < std::pair(b.path.first, b.path.second);
    });
    ghosts = std::move(brightest);
  }
  return ghosts;
}

namespace {

template <int N>
CompiledLens compile_with(const Lens& traced, const CompileOptions& options, double lambda0, double image_distance,
                          std::size_t first_aperture) {
  using Poly = TruncPoly<double, N>;
  const int D = options.degree;
  PlaneRay<Poly> ray{Poly::variable(0, D), Poly::variable(1, D), Poly::variable(2, D), Poly::variable(3, D), 1.0};
  // Each medium's index, once per material: a constant, or with the wavelength as variable 4 the
  // dispersion formula expanded in lambda - lambda0.
  std::map<const OpticalMaterial*, Poly> cache;
  auto index = [&](const OpticalMaterial& m) -> Poly {
    auto it = cache.find(&m);
    if (it != cache.end()) return it->second;
    Poly n;
    if constexpr (N == 5)
      n = m.index(Poly::variable(4, D, lambda0));
    else
      n = Poly(m.get_index(lambda0));
    return cache.emplace(&m, n).first->second;
  };
  // The wavelength, for the absorption and the coatings: the fifth variable, or lambda0.
  Poly lambda;
  if constexpr (N == 5)
    lambda = Poly::variable(4, D, lambda0);
  else
    lambda = Poly(lambda0);
  CompiledLens out;
  const std::size_t stop_index = aperture_stop(traced);
  auto record = [&](std::size_t i, const Poly& hit_x, const Poly& hit_y) {
    if (i >= first_aperture) {
      Aperture a;
      a.surface = static_cast<int>(i - first_aperture);
      a.stop = i == stop_index;
      a.radius = traced.surfaces[i].semi_diameter;
      a.obscuration = traced.surfaces[i].obscuration;
      a.x = SparsePoly::from(hit_x);
      a.y = SparsePoly::from(hit_y);
      out.apertures.push_back(std::move(a));
    }
    return BlockReason::none;
  };
  Poly transmittance;
  int at = -1;
  const BlockReason reason = trace_lens(traced, ray, index, &lambda, image_distance, record, transmittance, at);
  if (reason != BlockReason::none)
    throw Error(fmt::format("the axis ray is blocked at surface {} ({}): the lens has no axis to expand about", at,
                            to_string(reason)));
  if (options.lambert) transmittance = transmittance * sqrt(1.0 - ray.dx * ray.dx - ray.dy * ray.dy);
  out.num_vars = N;
  out.main = {SparsePoly::from(ray.x), SparsePoly::from(ray.y), SparsePoly::from(ray.dx), SparsePoly::from(ray.dy)};
  out.modulation = SparsePoly::from(transmittance);
  out.output_dir = ray.dir;
  return out;
}

}  // namespace

void check_wavelength(const Lens& lens, double lambda0) {
  if (!(lambda0 >= 200 && lambda0 <= 20000))
    throw Error("--wavelength", fmt::format("must be between 200 and 20000 nm, got {}", lambda0));
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const auto& m = lens.surfaces[i].material;
    if (!m.in_range(lambda0))
      throw Error("--wavelength", fmt::format("{} nm is outside the range of glass {} on surface {} ({:g} to {:g} nm)",
                                              lambda0, m.name(), i, m.min_lambda_nm(), m.max_lambda_nm()));
  }
}

CompiledLens compile_lens(const Lens& lens, const CompileOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (options.degree < 1 || options.degree > kMaxDegree)
    throw Error("--degree", fmt::format("must be between 1 and {}, got {}", kMaxDegree, options.degree));
  if (!options.fit) check_compile_cost(estimate_compile_cost(lens, options), machine_memory_bytes());
  const double lambda0 = std::isnan(options.wavelength_nm) ? lens.wavelength_nm : options.wavelength_nm;
  check_wavelength(lens, lambda0);
  const ParaxialData para = paraxial(lens, lambda0);
  double image_distance = image_distance_of(lens, NAN);
  if (options.focus_auto) {
    image_distance = para.y.image_distance;
    if (!std::isfinite(image_distance))
      throw Error("--focus", "the lens is afocal in the y section: it has no paraxial focus");
  }
  bool mirrors = false;
  for (const auto& s : lens.surfaces) mirrors = mirrors || s.reflect;
  if (options.reverse && mirrors) throw Error("--reverse", "reverse tracing of lenses with mirrors is not supported");

  Lens traced = lens;
  std::size_t first_aperture = 0;
  double traced_image_distance = image_distance;
  if (options.reverse) {
    traced = reversed_lens(lens, image_distance);
    first_aperture = 1;
    traced_image_distance = 0.0;
  }
  CompiledLens out;
  if (!options.fit)
    out = options.spectral ? compile_with<5>(traced, options, lambda0, traced_image_distance, first_aperture)
                           : compile_with<4>(traced, options, lambda0, traced_image_distance, first_aperture);
  out.name = lens.name;
  out.degree = options.degree;
  out.wavelength_nm = lambda0;
  out.reverse = options.reverse;
  out.lambert = options.lambert;
  out.image_distance_mm = image_distance;
  out.paraxial = para;
  if (options.fit) {
    out.num_vars = options.spectral ? 5 : 4;
    int reflections = 0;
    for (const auto& s : lens.surfaces) reflections += s.reflect;
    out.output_dir = reflections % 2 ? -1.0 : 1.0;
    fit_lens(lens, traced, first_aperture, traced_image_distance, options, out);
  } else if (options.aperture_degree > 0 && options.aperture_degree < options.degree)
    for (Aperture& a : out.apertures) {
      a.x = truncate_terms(a.x, options.aperture_degree);
      a.y = truncate_terms(a.y, options.aperture_degree);
    }
  // The symmetric form, once (a fit made it already): pruning keeps it, everything after reads it.
  if (!out.symmetric) out.symmetric = find_symmetric_form(out);
  if (options.prune_apertures) prune_apertures(lens, out);
  if (options.prune_um > 0) prune_terms(lens, out, options.prune_um);
  out.compile_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

ExactReference exact_reference(const Lens& lens, const CompiledLens& c) {
  ExactReference r;
  r.lens = c.reverse ? reversed_lens(lens, c.image_distance_mm) : lens;
  r.options.image_distance_mm = c.reverse ? 0.0 : c.image_distance_mm;
  r.options.lambert = c.lambert;
  return r;
}

bool in_domain(const CompiledLens& c, const RayIn& ray) {
  if (!c.domain.fitted) return true;
  if (!(ray.dx * ray.dx + ray.dy * ray.dy < 1)) return false;
  double v[5] = {ray.x, ray.y, ray.dx, ray.dy, ray.lambda_nm - c.wavelength_nm};
  c.input.apply(v);
  return c.domain.contains(v, c.num_vars);
}

TraceResult evaluate_compiled(const CompiledLens& c, const RayIn& ray) {
  TraceResult out;
  // The wavelength matters (and must be finite) only to a spectral system.
  if (!std::isfinite(ray.x) || !std::isfinite(ray.y) || !std::isfinite(ray.dx) || !std::isfinite(ray.dy) ||
      (c.num_vars == 5 && !std::isfinite(ray.lambda_nm)) || !(ray.dx * ray.dx + ray.dy * ray.dy < 1.0)) {
    out.reason = BlockReason::invalid_ray;
    return out;
  }
  double x[5] = {ray.x, ray.y, ray.dx, ray.dy, ray.lambda_nm - c.wavelength_nm};
  c.input.apply(x);
  for (const Aperture& a : c.apertures) {
    const double ax = a.x.evaluate(x), ay = a.y.evaluate(x);
    if (!a.passes(ax * ax + ay * ay)) {
      out.reason = a.stop ? BlockReason::stop : BlockReason::rim;
      out.surface = a.surface;
      return out;
    }
  }
  double y[4];
  for (int k = 0; k < 4; ++k) y[k] = c.main[k].evaluate(x);
  const double t = c.modulation.evaluate(x);
  if (!std::isfinite(y[0]) || !std::isfinite(y[1]) || !std::isfinite(y[2]) || !std::isfinite(y[3]) ||
      !std::isfinite(t) || !(y[2] * y[2] + y[3] * y[3] < 1.0)) {
    out.reason = BlockReason::miss;
    out.surface = static_cast<int>(c.apertures.size());
    return out;
  }
  out.x = y[0];
  out.y = y[1];
  out.dx = y[2];
  out.dy = y[3];
  out.transmittance = t;
  return out;
}

CompileCost estimate_compile_cost(const Lens& lens, const CompileOptions& options) {
  CompileCost c;
  c.num_vars = options.spectral ? 5 : 4;
  c.degree = options.degree;
  c.surfaces = lens.surfaces.size() + (options.reverse ? 1 : 0);  // reverse adds the sensor plane
  // C(n, k) in double: the counts overflow nothing, and the estimate need not be exact.
  const int n = c.num_vars, d = std::max(c.degree, 0);
  const double monomials = binomial<double>(n + d, n);
  const double pairs = binomial<double>(2 * n + d, 2 * n);
  // The table, its row offsets and per-monomial data; lower-degree indices add about a quarter.
  c.product_table_bytes = 1.25 * (4 * pairs + monomials * (8 + n + 6));
  c.polynomial_bytes = (96.0 + 4.0 * static_cast<double>(c.surfaces)) * monomials * 8;
  c.result_bytes = (5.0 + 2.0 * static_cast<double>(c.surfaces)) * monomials * (8 + n);
  c.bytes = c.product_table_bytes + c.polynomial_bytes + c.result_bytes;
  c.seconds = 5e-4 + 2e-8 * pairs * static_cast<double>(std::max<std::size_t>(c.surfaces, 1));
  return c;
}

double machine_memory_bytes() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  double bytes = pages > 0 && page > 0 ? static_cast<double>(pages) * static_cast<double>(page) : kInfinity;
  // A container's limit (cgroup v2, then v1) is what the process really has.
  for (const char* path : {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
    std::ifstream in(path);
    double limit = 0;
    if (in >> limit && limit > 0) bytes = std::min(bytes, limit);
  }
  return bytes;
}

void check_compile_cost(const CompileCost& cost, double memory_bytes) {
  if (!(cost.bytes > memory_bytes)) return;
  constexpr double GiB = 1024.0 * 1024.0 * 1024.0;
  // The message starts with the flag, so it is its own "where".
  throw Error(
      fmt::format("--degree {} with {} variables needs about {:.3g} GiB, more than the {:.3g} GiB this machine "
                  "has",
                  cost.degree, cost.num_vars, cost.bytes / GiB, memory_bytes / GiB));
}

RaySetOptions ray_set_options_for(const CompiledLens& c, int target_rays) {
  RaySetOptions ro;
  ro.target_rays = target_rays;
  ro.spectral = c.num_vars == 5;
  ro.wavelength_nm = c.wavelength_nm;
  ro.reverse = c.reverse;
  ro.image_distance_mm = c.image_distance_mm;
  return ro;
}

}  // namespace polyopt
