#include "compile/fit.h"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "base/error.h"
#include "base/parallel.h"
#include "compile/ray_aiming.h"
#include "compile/ray_set.h"
#include "compile/symmetric_form.h"
#include "optics/paraxial.h"

namespace polyopt {
namespace {

/// Uniform numbers in [0, 1) from the 64-bit Mersenne twister, whose sequence the C++ standard
/// fixes (its distributions it does not: the same seed must give the same blob everywhere).
class Uniform {
 public:
  explicit Uniform(std::uint64_t seed) : engine_(seed) {}
  double operator()() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double operator()(double lo, double hi) { return lo + (hi - lo) * (*this)(); }

 private:
  std::mt19937_64 engine_;
};

/// One traced training ray.
struct TrainingRay {
  std::array<double, 5> in{};   ///< x, y, dx, dy, lambda - lambda0
  bool passes = false;          ///< through every aperture: the exact tracer's verdict
  std::array<double, 4> out{};  ///< x, y, dx, dy at the output plane, when it passes
  double transmittance = 0;
  std::vector<std::array<double, 2>> hits;  ///< per traced surface, rims ignored; NaN where the ray fails
};

/// How a ray is made from its field point (f0, f1) and its aiming variables (u, v).
enum class FieldKind {
  direction,     ///< object at infinity: field = (dx, dy), aiming = (x, y) on the first vertex plane
  object_point,  ///< finite object: field = the object point, aiming = (x, y) on the first vertex plane
  sensor_point,  ///< reverse: field = (x, y) on the sensor, aiming = (dx, dy)
};

struct Field {
  FieldKind kind = FieldKind::direction;
  std::array<double, 2> half{};         ///< half-widths of the box the field points are drawn from
  double object_distance = 0;           ///< object_point: object to first vertex, mm
  std::array<double, 2> sensor_half{};  ///< forward: field points whose chief ray lands outside are skipped
  /// Forward: field points whose chief ray lands farther from the centre are skipped too (a
  /// fisheye's image circle ends inside the sensor; its rim is trained only as far as the field
  /// the standard rays reach, 7 % beyond).
  double image_radius = 0;
  /// Forward: after the first vertex, the plane the chief rays of the standard ray set cross
  /// nearest the axis (least squares): the real entrance pupil, averaged over the field (NaN when
  /// no chief ray is tilted).
  double chief_pupil = NAN;
  double entrance_pupil = 0;  ///< paraxial, from the first vertex: the chief ray's first guess

  RayIn make(double f0, double f1, double u, double v, double lambda) const {
    switch (kind) {
      case FieldKind::direction: return RayIn{u, v, f0, f1, lambda};
      case FieldKind::object_point: {
        const double vx = u - f0, vy = v - f1, n = std::sqrt(vx * vx + vy * vy + object_distance * object_distance);
        return RayIn{u, v, vx / n, vy / n, lambda};
      }
      case FieldKind::sensor_point: return RayIn{f0, f1, u, v, lambda};
    }
    return {};
  }
  /// A first guess of the chief ray's aiming variables.
  std::array<double, 2> chief_guess(double f0, double f1) const {
    switch (kind) {
      case FieldKind::direction: return {-entrance_pupil * f0, -entrance_pupil * f1};
      case FieldKind::object_point: {
        const double t = entrance_pupil / (object_distance + entrance_pupil);
        return std::isfinite(t) ? std::array<double, 2>{f0 * t, f1 * t} : std::array<double, 2>{0, 0};
      }
      case FieldKind::sensor_point: return {0, 0};
    }
    return {0, 0};
  }
};

/// The field a fit covers: the sensor (reverse), or the box of the field points of the standard
/// ray set (which aims real chief rays at the sensor's edges and corners), 10 % larger.
Field field_of(const Lens& lens, const CompiledLens& c) {
  Field f;
  const double hw = lens.sensor_width_mm / 2, hh = lens.sensor_height_mm / 2;
  if (c.reverse) {
    f.kind = FieldKind::sensor_point;
    f.half = {1.03 * hw, 1.03 * hh};
    return f;
  }
  f.kind = lens.object_at_infinity ? FieldKind::direction : FieldKind::object_point;
  f.object_distance = lens.object_distance_mm;
  f.sensor_half = {1.07 * hw, 1.07 * hh};
  f.entrance_pupil = std::isfinite(c.paraxial.y.entrance_pupil) ? c.paraxial.y.entrance_pupil : 0.0;
  RaySetOptions ro;
  ro.target_rays = 300;
  ro.wavelength_nm = c.wavelength_nm;
  ro.image_distance_mm = c.image_distance_mm;
  const RaySet set = standard_rays(lens, ro);
  const StopTracer stop(lens);
  double crossing = 0, slope2 = 0;  // sums of x t and t^2 over the chief rays, t = slope
  for (const RayIn& r : set.rays) {
    const auto at_stop = stop(r);
    if (std::hypot(at_stop[0], at_stop[1]) < 1e-6 * stop.stop_radius()) {
      const double dz = std::sqrt(1 - r.dx * r.dx - r.dy * r.dy);
      crossing += (r.x * r.dx + r.y * r.dy) / dz;
      slope2 += (r.dx * r.dx + r.dy * r.dy) / (dz * dz);
    }
    double p0 = r.dx, p1 = r.dy;
    if (f.kind == FieldKind::object_point) {
      const double dz = std::sqrt(1 - r.dx * r.dx - r.dy * r.dy);
      p0 = r.x - f.object_distance * r.dx / dz;
      p1 = r.y - f.object_distance * r.dy / dz;
    }
    f.half[0] = std::max(f.half[0], std::abs(p0));
    f.half[1] = std::max(f.half[1], std::abs(p1));
  }
  if (set.rays.empty())
    throw Error("--fit", "no ray of the lens's field could be aimed through its stop: there is nothing to fit");
  if (slope2 > 0) f.chief_pupil = -crossing / slope2;
  double reached = 0;
  for (double fraction : set.field) reached = std::max(reached, fraction);
  f.image_radius = 1.07 * reached * std::hypot(hw, hh);
  for (double& h : f.half) h *= 1.1;
  if (f.kind == FieldKind::direction)
    for (double& h : f.half) h = std::min(h, 0.9995);
  return f;
}

/// The wavelengths a spectral fit covers: 400-700 nm, within the range of every glass.
std::array<double, 2> wavelength_range(const Lens& lens) {
  std::array<double, 2> r{400, 700};
  for (const Surface& s : lens.surfaces) {
    r[0] = std::max(r[0], s.material.min_lambda_nm());
    r[1] = std::min(r[1], s.material.max_lambda_nm());
  }
  return r;
}

/// Traces a training ray once, rims ignored, so that its path through every surface it reaches
/// is known; it passes where the exact tracer with rims would pass it: every hit within its rim and
/// outside its central obscuration.
TrainingRay trace_training_ray(const Lens& traced, const RayIn& ray, double image_distance, bool lambert,
                               double lambda0, const InputVariables& input) {
  TrainingRay t;
  t.in = {ray.x, ray.y, ray.dx, ray.dy, ray.lambda_nm - lambda0};
  input.apply(t.in.data());
  TraceOptions o;
  o.image_distance_mm = image_distance;
  o.lambert = lambert;
  o.check_rims = false;
  o.hits = &t.hits;
  const TraceResult r = trace_exact(traced, ray, o);
  t.passes = r.valid();
  for (std::size_t i = 0; i < traced.surfaces.size() && t.passes; ++i)
    t.passes = traced.surfaces[i].within_rim(t.hits[i][0], t.hits[i][1]) &&
               !traced.surfaces[i].obscured(t.hits[i][0], t.hits[i][1]);
  if (t.passes) {
    t.out = {r.x, r.y, r.dx, r.dy};
    t.transmittance = r.transmittance;
  }
  return t;
}

/// The chief ray of the field point (f0, f1) aimed by continuation from the axis, whose chief
/// ray is the axis: where the first guess is too far off (a fisheye's outer field). The field
/// point walks out along its angle from the axis (for directions) or its radius.
bool aim_chief_from_axis(const StopTracer& stop, const Field& field, double f0, double f1, double lambda, double& cu,
                         double& cv) {
  const double s = std::hypot(f0, f1);
  const bool direction = field.kind == FieldKind::direction;
  const double angle = direction ? std::asin(std::min(s, 1.0)) : 0;
  auto make_at = [&](double t, double u, double v) {
    const double scale = direction && s > 0 ? std::sin(t * angle) / s : t;
    return field.make(scale * f0, scale * f1, u, v, lambda);
  };
  double u = 0, v = 0;
  if (!aim_by_continuation(stop, make_at, 0, 0, u, v)) return false;
  cu = u;
  cv = v;
  return true;
}

/// Field points uniform over the field box, and for each, rays aimed at points uniform over a
/// disc 8 % larger than the stop, until `options.train_rays` rays pass the lens.
std::vector<TrainingRay> training_rays(const Lens& traced, const Field& field, const CompiledLens& c,
                                       double image_distance, const CompileOptions& options,
                                       const std::array<double, 2>& lambdas) {
  constexpr int kPerField = 32;
  const StopTracer stop(traced);
  const double stop_radius = 1.08 * stop.stop_radius();
  Uniform uniform(options.seed);
  std::vector<TrainingRay> rays;
  std::size_t passing = 0;
  const std::size_t wanted = static_cast<std::size_t>(std::max(options.train_rays, 1));
  // Bounded work: a lens whose field points mostly fail gets as many attempts as 20 times the
  // field points a lens needs where every one succeeds.
  const std::size_t attempts = 20 * (wanted / kPerField + 1) + 1000;
  for (std::size_t attempt = 0; attempt < attempts && passing < wanted; ++attempt) {
    // Half the field points uniform over the box, half uniform in radius over its outer 30 % (the
    // corners of a wide angle's field are where a fit runs out of rays first: on the 20 mm ultra
    // wide this halves the error over 80-100 % of the field at no cost inside).
    double f0, f1;
    if (attempt % 2 == 0) {
      f0 = uniform(-field.half[0], field.half[0]);
      f1 = uniform(-field.half[1], field.half[1]);
    } else {
      const double rho = std::sqrt(2.0) * (0.7 + 0.3 * uniform()), phi = 2 * M_PI * uniform();
      f0 = rho * std::cos(phi) * field.half[0];
      f1 = rho * std::sin(phi) * field.half[1];
      if (std::abs(f0) > field.half[0] || std::abs(f1) > field.half[1]) continue;
    }
    const double lambda = c.num_vars == 5 ? uniform(lambdas[0], lambdas[1]) : c.wavelength_nm;
    if (field.kind == FieldKind::direction && !(f0 * f0 + f1 * f1 < 0.999)) continue;
    auto make = [&](double u, double v) { return field.make(f0, f1, u, v, lambda); };
    auto [cu, cv] = field.chief_guess(f0, f1);
    if (!aim(stop, make, 0, 0, cu, cv) && !aim_chief_from_axis(stop, field, f0, f1, lambda, cu, cv)) continue;
    if (field.kind != FieldKind::sensor_point) {
      TraceOptions o;
      o.check_rims = false;
      o.image_distance_mm = image_distance;
      const TraceResult chief = trace_exact(traced, make(cu, cv), o);
      if (!chief.valid() || std::abs(chief.x) > field.sensor_half[0] || std::abs(chief.y) > field.sensor_half[1] ||
          std::hypot(chief.x, chief.y) > field.image_radius)
        continue;
    }
    for (int k = 0; k < kPerField; ++k) {
      const double r = stop_radius * std::sqrt(uniform()), phi = 2 * M_PI * uniform();
      double u = cu, v = cv;
      if (!aim_from_centre(stop, make, r * std::cos(phi), r * std::sin(phi), u, v, 3)) continue;
      const RayIn ray = make(u, v);
      if (!(ray.dx * ray.dx + ray.dy * ray.dy < 1)) continue;
      rays.push_back(trace_training_ray(traced, ray, image_distance, c.lambert, c.wavelength_nm, c.input));
      passing += rays.back().passes;
    }
  }
  return rays;
}

/// Rays per unknown a fit needs at the least: enough to determine its basis several times over.
constexpr std::size_t kRaysPerUnknown = 3;

/// How much wider than the rays drawn that pass the fitted domain is (the rim stretch ends at its
/// rim): their extremes are random, the field and pupil having been sampled with margins.
constexpr double kDomainMargin = 1.02;

/// The rim stretch a forward fit tries beside none, unless --fit-rim-stretch says (InputVariables):
/// on the fast lenses of the corpus 0.4 leaves the least error, 0.3 and 0.5 nearly as little
/// (docs/fitting.md, The rim stretch).
constexpr double kAutoRimStretch = 0.4;
/// ... and keeps only where it lowers the training RMS to this fraction or less. The stretch costs
/// the rim tests and the stop's position some accuracy (its inverse is no polynomial, so what is
/// nearly linear in the pupil position no longer is), which the image's gain must pay for: the
/// 28 mm wide angle's fit of degree 9 gains 7 % with it, and its sampled rays would cross the stop
/// 0.25 % of its radius from their aim instead of 0.006 %.
constexpr double kAutoRimGain = 0.75;

/// The rays and the degree an aperture test is fitted with, unless --aperture-degree says.
constexpr std::size_t kApertureRays = 8000;
constexpr int kApertureDegree = 7;

// --- Bases ------------------------------------------------------------------------------------

/// The scale of each input variable: the largest |value| over the training rays (positions and
/// directions by their radius in the symmetric form), so every scaled variable is within [-1, 1].
using Scales = std::array<double, 5>;

/// Scaled input variables of a ray.
std::array<double, 5> scaled(const TrainingRay& t, const Scales& s) {
  return {t.in[0] / s[0], t.in[1] / s[1], t.in[2] / s[2], t.in[3] / s[3], t.in[4] / s[4]};
}

/// Positions and directions scaled by their largest radius (one scale per pair keeps the
/// invariants exact), the wavelength by its largest offset from lambda0.
Scales scales_of(const std::vector<TrainingRay>& rays) {
  Scales s{1e-300, 1e-300, 1e-300, 1e-300, 1e-300};
  for (const TrainingRay& r : rays) {
    s[0] = std::max(s[0], std::hypot(r.in[0], r.in[1]));
    s[2] = std::max(s[2], std::hypot(r.in[2], r.in[3]));
    s[4] = std::max(s[4], std::abs(r.in[4]));
  }
  s[1] = s[0];
  s[3] = s[2];
  return s;
}

/// Rays standing for bare inputs, for the least-squares core.
std::vector<TrainingRay> as_rays(const std::vector<std::array<double, 5>>& inputs) {
  std::vector<TrainingRay> rays(inputs.size());
  for (std::size_t i = 0; i < inputs.size(); ++i) rays[i].in = inputs[i];
  return rays;
}

std::vector<std::size_t> all_rows(std::size_t n) {
  std::vector<std::size_t> rows(n);
  for (std::size_t i = 0; i < n; ++i) rows[i] = i;
  return rows;
}

double ipow(double x, int e) {
  double r = 1;
  for (int i = 0; i < e; ++i) r *= x;
  return r;
}

/// The scaled invariants of a ray: rho, mu, nu, dl.
std::array<double, 4> invariants(const std::array<double, 5>& v) {
  return {v[0] * v[0] + v[1] * v[1], v[2] * v[2] + v[3] * v[3], v[0] * v[2] + v[1] * v[3], v[4]};
}

double invariant_monomial(const std::array<double, 4>& inv, const std::array<int, 4>& e) {
  return ipow(inv[0], e[0]) * ipow(inv[1], e[1]) * ipow(inv[2], e[2]) * ipow(inv[3], e[3]);
}

/// What an invariant monomial's coefficient is divided by to undo the scaling: the scale of each
/// ray variable to the power it appears with (rho = x^2 + y^2 counts position twice, ...).
double invariant_scale(const std::array<int, 4>& e, const Scales& s) {
  return ipow(s[0], 2 * e[0] + e[2]) * ipow(s[2], 2 * e[1] + e[2]) * ipow(s[4], e[3]);
}

/// Ray monomials x^e0 y^e1 dx^e2 dy^e3 dl^e4 of total degree <= max_degree whose degree in
/// (x, dx) has parity px and in (y, dy) parity py: what the lens's mirror planes x = 0 and y = 0
/// allow (x' is odd in (x, dx) and even in (y, dy), a scalar is even in both).
std::vector<std::array<int, 5>> parity_basis(int max_degree, int num_vars, int px, int py) {
  std::vector<std::array<int, 5>> exps;
  const int last = num_vars == 5 ? max_degree : 0;
  for (int d = 0; d <= max_degree; ++d)
    for (int a = d; a >= 0; --a)
      for (int b = d - a; b >= 0; --b)
        for (int c = d - a - b; c >= 0; --c)
          for (int e = std::min(d - a - b - c, last); e >= 0; --e) {
            const int f = d - a - b - c - e;
            if (num_vars == 4 && e != 0) continue;
            if ((a + c) % 2 != px || (b + f) % 2 != py) continue;
            exps.push_back({a, b, c, f, e});
          }
  return exps;
}

// --- Least squares ----------------------------------------------------------------------------

/// The `k` columns of `m` that fit `t` best when chosen one at a time, each the column that most
/// reduces the residual once orthogonalised against those already chosen (orthogonal least
/// squares); in increasing order.
std::vector<int> select_columns(const Eigen::MatrixXd& m, const Eigen::VectorXd& t, int k) {
  Eigen::MatrixXd residual_columns = m;
  Eigen::VectorXd r = t;
  const Eigen::VectorXd initial = m.colwise().squaredNorm().transpose();
  Eigen::VectorXd norm2 = initial;
  std::vector<bool> used(static_cast<std::size_t>(m.cols()), false);
  std::vector<int> chosen;
  for (int step = 0; step < k; ++step) {
    const Eigen::VectorXd correlation = residual_columns.transpose() * r;
    int best = -1;
    double best_score = -1;
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      // A column already spanned by the chosen ones (to round-off) can add nothing.
      if (used[j] || !(norm2[j] > 1e-20 * initial[j]) || initial[j] == 0) continue;
      const double score = correlation[j] * correlation[j] / norm2[j];
      if (score > best_score) {
        best_score = score;
        best = static_cast<int>(j);
      }
    }
    if (best < 0) break;
    used[best] = true;
    chosen.push_back(best);
    const Eigen::VectorXd q = residual_columns.col(best) / std::sqrt(norm2[best]);
    r -= q * q.dot(r);
    const Eigen::RowVectorXd projection = q.transpose() * residual_columns;
    residual_columns -= q * projection;
    norm2 = residual_columns.colwise().squaredNorm().transpose();
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

/// Householder QR (blocked, fast) when the basis is well determined on the rays; column pivoting
/// when it is not (a basis function the rays do not tell from the others). With a ridge,
/// Tikhonov: min |m c - t|^2 + ridge rows |c|^2, as the least-squares problem [m; sqrt(ridge rows) I].
Eigen::VectorXd qr_solve(const Eigen::MatrixXd& m, const Eigen::VectorXd& target, double ridge = 0) {
  if (ridge > 0) {
    Eigen::MatrixXd a(m.rows() + m.cols(), m.cols());
    a.topRows(m.rows()) = m;
    a.bottomRows(m.cols()) =
        std::sqrt(ridge * static_cast<double>(m.rows())) * Eigen::MatrixXd::Identity(m.cols(), m.cols());
    Eigen::VectorXd t = Eigen::VectorXd::Zero(a.rows());
    t.head(m.rows()) = target;
    return qr_solve(a, t);
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(m);
  const auto diagonal = qr.matrixQR().diagonal().cwiseAbs();
  if (diagonal.size() > 0 && diagonal.minCoeff() > 1e-10 * diagonal.maxCoeff()) return qr.solve(target);
  return m.colPivHouseholderQr().solve(target);
}

/// The coefficients of the columns of `m` for `target` (in the target's units), with at most
/// max_terms of them non-zero (0 = all), chosen greedily by select_columns; and, when asked, the
/// squared residual.
///
/// They are what a float kernel can evaluate. A high-degree fit on rays that fill their basis's
/// domain unevenly reaches its accuracy only with large coefficients that cancel, which in float
/// (24 bits) leaves the rounding of the largest term. The float error of a ray is about 2^-24
/// times the sum of the terms' magnitudes; while its RMS over the rays exceeds kFloatBudget of
/// the target's scale, the fit is regularised (ridge 1e-14 and up in steps of sqrt(10)): a little
/// of the double-precision accuracy is given up so that the kernel renderers run keeps it.
constexpr double kFloatEpsilon = 0x1.0p-24;
constexpr double kFloatBudget = 1e-5;

Eigen::VectorXd solve(const Eigen::MatrixXd& m, const Eigen::VectorXd& target, int max_terms,
                      double* residual2 = nullptr) {
  // Every target is solved at a scale near 1.
  const double largest = target.cwiseAbs().maxCoeff();
  const double ts = largest > 0 && std::isfinite(largest) ? largest : 1.0;
  const Eigen::VectorXd t = target / ts;
  std::vector<int> chosen;
  if (max_terms > 0 && max_terms < m.cols()) {
    chosen = select_columns(m, t, max_terms);
  } else {
    chosen.resize(static_cast<std::size_t>(m.cols()));
    for (std::size_t j = 0; j < chosen.size(); ++j) chosen[j] = static_cast<int>(j);
  }
  Eigen::MatrixXd sub(m.rows(), static_cast<Eigen::Index>(chosen.size()));
  for (std::size_t j = 0; j < chosen.size(); ++j) sub.col(static_cast<Eigen::Index>(j)) = m.col(chosen[j]);
  const Eigen::MatrixXd magnitudes = sub.cwiseAbs();
  auto float_error = [&](const Eigen::VectorXd& c) {
    return kFloatEpsilon * std::sqrt((magnitudes * c.cwiseAbs()).squaredNorm() / static_cast<double>(sub.rows()));
  };
  Eigen::VectorXd c = qr_solve(sub, t);
  for (double ridge = 1e-14; float_error(c) > kFloatBudget && ridge < 1e-5; ridge *= std::sqrt(10.0))
    c = qr_solve(sub, t, ridge);
  c *= ts;
  if (residual2) *residual2 = (sub * c - target).squaredNorm();
  Eigen::VectorXd full = Eigen::VectorXd::Zero(m.cols());
  for (std::size_t j = 0; j < chosen.size(); ++j) full[chosen[j]] = c[static_cast<Eigen::Index>(j)];
  return full;
}

/// A basis function as a term of the polynomial it becomes: its exponents in that polynomial's
/// variables, and what its coefficient is divided by to undo the scaling of the variables.
struct BasisTerm {
  std::array<int, 5> exponents{};
  double scale = 1;
};

/// The polynomial in `num_vars` variables whose terms are `terms` with the coefficients
/// c[first], c[first + 1], ...; zero coefficients (not chosen) are left out.
SparsePoly sparse_from(const Eigen::VectorXd& c, Eigen::Index first, const std::vector<BasisTerm>& terms,
                       int num_vars) {
  SparsePoly p;
  p.num_vars = num_vars;
  for (std::size_t j = 0; j < terms.size(); ++j) {
    const double coefficient = c[first + static_cast<Eigen::Index>(j)];
    if (coefficient == 0) continue;
    p.coefficients.push_back(coefficient / terms[j].scale);
    for (int i = 0; i < num_vars; ++i) p.exponents.push_back(static_cast<std::uint8_t>(terms[j].exponents[i]));
  }
  return p;
}

// --- The symmetric form -----------------------------------------------------------------------

/// The invariant monomials of ray degree <= max_degree as basis terms: rho^a mu^b nu^c dl^e,
/// times the extra scale of the ray variable they multiply (1 for scalars).
std::vector<BasisTerm> invariant_terms(int max_degree, bool spectral, const Scales& s, double times) {
  std::vector<BasisTerm> terms;
  for (const auto& e : invariant_exponents(max_degree, spectral))
    terms.push_back({{e[0], e[1], e[2], e[3], 0}, invariant_scale(e, s) * times});
  return terms;
}

/// Fits vector outputs (fx, fy) = a (x, y) + b (dx, dy), one per column pair of `targets` (rows
/// 2 per ray: the x component, then y), over the rays `rows`.
std::vector<RadialPair> fit_pairs(const std::vector<TrainingRay>& rays, const std::vector<std::size_t>& rows,
                                  const std::vector<std::array<double, 2>>& targets_x_y, std::size_t outputs,
                                  int degree, bool spectral, const Scales& s, int max_terms,
                                  double* first_residual2 = nullptr) {
  const auto basis = invariant_exponents(degree - 1, spectral);
  const Eigen::Index nb = static_cast<Eigen::Index>(basis.size()), n = static_cast<Eigen::Index>(rows.size());
  Eigen::MatrixXd m(2 * n, 2 * nb);
  Eigen::MatrixXd t(2 * n, static_cast<Eigen::Index>(outputs));
  for (Eigen::Index r = 0; r < n; ++r) {
    const auto v = scaled(rays[rows[r]], s);
    const auto inv = invariants(v);
    for (Eigen::Index j = 0; j < nb; ++j) {
      const double mono = invariant_monomial(inv, basis[j]);
      m(r, j) = mono * v[0];
      m(r, nb + j) = mono * v[2];
      m(n + r, j) = mono * v[1];
      m(n + r, nb + j) = mono * v[3];
    }
    for (std::size_t k = 0; k < outputs; ++k) {
      t(r, static_cast<Eigen::Index>(k)) = targets_x_y[r * outputs + k][0];
      t(n + r, static_cast<Eigen::Index>(k)) = targets_x_y[r * outputs + k][1];
    }
  }
  const int ni = spectral ? 4 : 3;
  const auto a_terms = invariant_terms(degree - 1, spectral, s, s[0]);
  const auto b_terms = invariant_terms(degree - 1, spectral, s, s[2]);
  std::vector<RadialPair> pairs;
  for (std::size_t k = 0; k < outputs; ++k) {
    const Eigen::VectorXd c =
        solve(m, t.col(static_cast<Eigen::Index>(k)), max_terms, k == 0 ? first_residual2 : nullptr);
    pairs.push_back(RadialPair{sparse_from(c, 0, a_terms, ni), sparse_from(c, nb, b_terms, ni)});
  }
  return pairs;
}

SparsePoly fit_scalar_invariant(const std::vector<TrainingRay>& rays, const std::vector<std::size_t>& rows,
                                const std::vector<double>& target_values, int degree, bool spectral, const Scales& s,
                                int max_terms) {
  const auto basis = invariant_exponents(degree, spectral);
  const Eigen::Index nb = static_cast<Eigen::Index>(basis.size()), n = static_cast<Eigen::Index>(rows.size());
  Eigen::MatrixXd m(n, nb);
  Eigen::VectorXd t(n);
  for (Eigen::Index r = 0; r < n; ++r) {
    const auto inv = invariants(scaled(rays[rows[r]], s));
    for (Eigen::Index j = 0; j < nb; ++j) m(r, j) = invariant_monomial(inv, basis[j]);
    t[r] = target_values[r];
  }
  return sparse_from(solve(m, t, max_terms), 0, invariant_terms(degree, spectral, s, 1.0), spectral ? 4 : 3);
}

// --- The general form -------------------------------------------------------------------------

/// Fits scalar functions of the ray in the parity basis (px, py), one per column of `targets`.
std::vector<SparsePoly> fit_general(const std::vector<TrainingRay>& rays, const std::vector<std::size_t>& rows,
                                    const Eigen::MatrixXd& targets, int degree, int num_vars, int px, int py,
                                    const Scales& s, int max_terms, double* first_residual2 = nullptr) {
  const auto basis = parity_basis(degree, num_vars, px, py);
  const Eigen::Index nb = static_cast<Eigen::Index>(basis.size()), n = static_cast<Eigen::Index>(rows.size());
  Eigen::MatrixXd m(n, nb);
  for (Eigen::Index r = 0; r < n; ++r) {
    const auto v = scaled(rays[rows[r]], s);
    for (Eigen::Index j = 0; j < nb; ++j) {
      double mono = 1;
      for (int i = 0; i < 5; ++i) mono *= ipow(v[i], basis[j][i]);
      m(r, j) = mono;
    }
  }
  std::vector<BasisTerm> terms;
  for (const auto& e : basis) {
    double scale = 1;
    for (int i = 0; i < 5; ++i) scale *= ipow(s[i], e[i]);
    terms.push_back({e, scale});
  }
  std::vector<SparsePoly> out;
  for (Eigen::Index k = 0; k < targets.cols(); ++k)
    out.push_back(
        sparse_from(solve(m, targets.col(k), max_terms, k == 0 ? first_residual2 : nullptr), 0, terms, num_vars));
  return out;
}

/// Fits every polynomial of `out` (the main system, the transmittance, the aperture tests) and
/// its domain to `rays` in out.input's variables (the rays' `in`), and returns the sum of the
/// squared image-position residuals over the rays that pass (`passing`).
double solve_fit(const std::vector<TrainingRay>& rays, const std::vector<std::size_t>& passing, const Lens& lens,
                 const Lens& traced, std::size_t first_aperture, const CompileOptions& options, bool rotational,
                 CompiledLens& out) {
  const int D = out.degree, N = out.num_vars;
  const bool spectral = N == 5;
  const Scales s = scales_of(rays);

  // The apertures, and the rays each is trained on: those that reach it past every earlier one
  // (with a 5 % margin, so a test is right a little beyond where an earlier one blocks).
  out.apertures.clear();
  std::vector<std::vector<std::size_t>> aperture_rows;
  std::vector<std::size_t> reaching(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) reaching[i] = i;
  const std::size_t stop_index = aperture_stop(traced);
  for (std::size_t i = first_aperture; i < traced.surfaces.size(); ++i) {
    Aperture a;
    a.surface = static_cast<int>(i - first_aperture);
    a.stop = i == stop_index;
    a.radius = traced.surfaces[i].semi_diameter;
    a.obscuration = traced.surfaces[i].obscuration;
    out.apertures.push_back(std::move(a));
    // The same position system serves the rim and the obscuration: the rays that hit the disc
    // train it too, and only those well inside the disc stop reaching the next surfaces.
    const double inner = 0.95 * traced.surfaces[i].obscuration;
    std::vector<std::size_t> rows, next;
    for (std::size_t r : reaching) {
      const auto& h = rays[r].hits[i];
      if (!std::isfinite(h[0]) || !std::isfinite(h[1])) continue;
      rows.push_back(r);
      const double r2 = h[0] * h[0] + h[1] * h[1];
      if (r2 <= std::pow(1.05 * traced.surfaces[i].semi_diameter, 2) && r2 >= inner * inner) next.push_back(r);
    }
    // A rim test needs less than the image: a few thousand rays determine it (evenly thinned, so
    // the same seed gives the same rows).
    if (rows.size() > kApertureRays) {
      std::vector<std::size_t> thinned;
      for (std::size_t k = 0; k < kApertureRays; ++k) thinned.push_back(rows[k * rows.size() / kApertureRays]);
      rows = std::move(thinned);
    }
    aperture_rows.push_back(std::move(rows));
    reaching = std::move(next);
  }
  // A rim test decides only the rays within its error of the rim: degree 7 puts that error in
  // micrometres on every corpus lens (vignetting agreement >= 99.5 %), at a fraction of the
  // terms (they are most of a kernel's work).
  const int aperture_degree = std::min(options.aperture_degree > 0 ? options.aperture_degree : kApertureDegree, D);

  double residual2 = 0;  // of the image position over the rays that pass
  if (rotational) {
    SymmetricForm form;
    form.num_invariants = spectral ? 4 : 3;
    std::vector<std::array<double, 2>> main_targets;
    std::vector<double> transmittance;
    for (std::size_t r : passing) {
      main_targets.push_back({rays[r].out[0], rays[r].out[1]});
      main_targets.push_back({rays[r].out[2], rays[r].out[3]});
      transmittance.push_back(rays[r].transmittance);
    }
    const auto pairs = fit_pairs(rays, passing, main_targets, 2, D, spectral, s, options.max_terms, &residual2);
    form.position = pairs[0];
    form.direction = pairs[1];
    form.transmittance = fit_scalar_invariant(rays, passing, transmittance, D, spectral, s, options.max_terms);
    for (std::size_t a = 0; a < out.apertures.size(); ++a) {
      const std::size_t i = first_aperture + a;
      std::vector<std::array<double, 2>> hits;
      for (std::size_t r : aperture_rows[a]) hits.push_back(rays[r].hits[i]);
      if (aperture_rows[a].size() < kRaysPerUnknown * 2 * invariant_exponents(aperture_degree - 1, spectral).size()) {
        // Too few rays reach it to fit anything: it is never the one that decides.
        form.apertures.push_back(
            RadialPair{SparsePoly{form.num_invariants, {}, {}}, SparsePoly{form.num_invariants, {}, {}}});
        continue;
      }
      form.apertures.push_back(
          fit_pairs(rays, aperture_rows[a], hits, 1, aperture_degree, spectral, s, options.max_terms)[0]);
    }
    expand_symmetric_form(form, out);
  } else {
    const Eigen::Index n = static_cast<Eigen::Index>(passing.size());
    Eigen::MatrixXd tx(n, 2), ty(n, 2), tt(n, 1);
    for (Eigen::Index k = 0; k < n; ++k) {
      const TrainingRay& r = rays[passing[k]];
      tx(k, 0) = r.out[0];
      tx(k, 1) = r.out[2];
      ty(k, 0) = r.out[1];
      ty(k, 1) = r.out[3];
      tt(k, 0) = r.transmittance;
    }
    double residual2_y = 0;
    const auto fx = fit_general(rays, passing, tx, D, N, 1, 0, s, options.max_terms, &residual2);
    const auto fy = fit_general(rays, passing, ty, D, N, 0, 1, s, options.max_terms, &residual2_y);
    residual2 += residual2_y;
    out.main = {fx[0], fy[0], fx[1], fy[1]};
    out.modulation = fit_general(rays, passing, tt, D, N, 0, 0, s, options.max_terms)[0];
    for (std::size_t a = 0; a < out.apertures.size(); ++a) {
      const std::size_t i = first_aperture + a;
      const auto& rows = aperture_rows[a];
      if (rows.size() < kRaysPerUnknown * parity_basis(aperture_degree, N, 1, 0).size()) {
        out.apertures[a].x = out.apertures[a].y = SparsePoly{N, {}, {}};
        continue;
      }
      const Eigen::Index m = static_cast<Eigen::Index>(rows.size());
      Eigen::MatrixXd hx(m, 1), hy(m, 1);
      for (Eigen::Index k = 0; k < m; ++k) {
        hx(k, 0) = rays[rows[k]].hits[i][0];
        hy(k, 0) = rays[rows[k]].hits[i][1];
      }
      out.apertures[a].x = fit_general(rays, rows, hx, aperture_degree, N, 1, 0, s, options.max_terms)[0];
      out.apertures[a].y = fit_general(rays, rows, hy, aperture_degree, N, 0, 1, s, options.max_terms)[0];
    }
  }

  // The domain: the box of the inputs of the rays that pass, symmetric about 0 as the lens is
  // (mirror planes x = 0 and y = 0) and kDomainMargin wider than the rays drawn; in the
  // wavelength, the range drawn from.
  out.domain = InputDomain{};
  out.domain.fitted = true;
  for (int v = 0; v < 4; ++v) {
    double m = 0;
    for (std::size_t r : passing) m = std::max(m, std::abs(rays[r].in[v]));
    out.domain.lo[v] = -kDomainMargin * m;
    out.domain.hi[v] = kDomainMargin * m;
  }
  if (spectral) {
    const auto lambdas = wavelength_range(lens);
    out.domain.lo[4] = lambdas[0] - out.wavelength_nm;
    out.domain.hi[4] = lambdas[1] - out.wavelength_nm;
  }
  return residual2;
}

}  // namespace

SparsePoly fit_parity_polynomial(const std::vector<std::array<double, 5>>& inputs, const std::vector<double>& values,
                                 int degree, int num_vars, int px, int py, int max_terms) {
  const auto rays = as_rays(inputs);
  const Scales s = scales_of(rays);
  Eigen::MatrixXd t(static_cast<Eigen::Index>(values.size()), 1);
  for (std::size_t i = 0; i < values.size(); ++i) t(static_cast<Eigen::Index>(i), 0) = values[i];
  return fit_general(rays, all_rows(rays.size()), t, degree, num_vars, px, py, s, max_terms)[0];
}

RadialPair fit_radial_pair(const std::vector<std::array<double, 5>>& inputs,
                           const std::vector<std::array<double, 2>>& values, int degree, bool spectral, int max_terms) {
  const auto rays = as_rays(inputs);
  const Scales s = scales_of(rays);
  return fit_pairs(rays, all_rows(rays.size()), values, 1, degree, spectral, s, max_terms)[0];
}

void fit_lens(const Lens& lens, const Lens& traced, std::size_t first_aperture, double traced_image_distance,
              const CompileOptions& options, CompiledLens& out) {
  const auto start = std::chrono::steady_clock::now();
  if (options.train_rays < 1 || options.train_rays > 10'000'000)
    throw Error("--train-rays", fmt::format("must be between 1 and 10000000, got {}", options.train_rays));
  if (options.max_terms < 0) throw Error("--max-terms", fmt::format("must be >= 0, got {}", options.max_terms));
  if (!std::isnan(options.fit_pupil_mm)) {
    if (!(std::abs(options.fit_pupil_mm) <= 1e4))
      throw Error("--fit-pupil-mm", fmt::format("must be a distance within +-10000 mm, got {}", options.fit_pupil_mm));
    if (out.reverse || options.fit_variables != FitVariables::pupil_angle)
      throw Error("--fit-pupil-mm",
                  "applies to a forward fit in the pupil and angle variables (not --reverse, not "
                  "--fit-variables ray)");
  }
  const int D = out.degree, N = out.num_vars;
  const bool spectral = N == 5;
  bool rotational = true;
  for (const Surface& s : traced.surfaces) rotational = rotational && s.profile == Profile::rotational;

  if (!std::isnan(options.fit_rim_stretch)) {
    if (!(options.fit_rim_stretch >= 0 && options.fit_rim_stretch < 1))
      throw Error("--fit-rim-stretch", fmt::format("must be in [0, 1) or auto, got {}", options.fit_rim_stretch));
    if (options.fit_rim_stretch > 0 && (out.reverse || options.fit_variables != FitVariables::pupil_angle))
      throw Error("--fit-rim-stretch",
                  "applies to a forward fit in the pupil and angle variables (not --reverse, "
                  "not --fit-variables ray)");
  }
  const Field field = field_of(lens, out);
  // A forward system is fitted in the entrance-pupil and angle variables (InputVariables); a
  // reverse one starts on the sensor, where the rays' positions are the field, and keeps the ray.
  out.input = InputVariables{};
  if (!out.reverse && options.fit_variables == FitVariables::pupil_angle) {
    out.input.pupil_angle = true;
    // The real entrance pupil rather than the paraxial one: a fisheye's moves forward by a third
    // of its focal length over the field, and on the paraxial plane its outer field's rays cross
    // so far out that the pupil of the axis is a speck of the scaled range (the 8 mm fisheye's
    // fit of degree 11 goes from 5.1 to 0.7 um over 0-80 % of the field).
    out.input.pupil_mm = std::isfinite(options.fit_pupil_mm)            ? options.fit_pupil_mm
                         : std::isfinite(field.chief_pupil)             ? field.chief_pupil
                         : std::isfinite(out.paraxial.y.entrance_pupil) ? out.paraxial.y.entrance_pupil
                                                                        : 0.0;
  }
  std::vector<TrainingRay> rays =
      training_rays(traced, field, out, traced_image_distance, options, wavelength_range(lens));
  std::vector<std::size_t> passing;
  for (std::size_t i = 0; i < rays.size(); ++i)
    if (rays[i].passes) passing.push_back(i);
  const std::size_t unknowns =
      rotational ? 2 * invariant_exponents(D - 1, spectral).size() : parity_basis(D, N, 1, 0).size();
  if (passing.size() < kRaysPerUnknown * unknowns)
    throw Error("--fit", fmt::format("only {} of {} traced rays pass the lens, too few for {} unknowns at degree {} "
                                     "(raise --train-rays or lower --degree)",
                                     passing.size(), rays.size(), unknowns, D));

  // The rim stretch: the one asked for, or (by default, on a forward fit in the pupil variables)
  // none and 0.4, the second where it leaves a training RMS smaller by a quarter. The stretch
  // ends at the rim of the domain: the pupil positions of the rays that pass, kDomainMargin wider
  // than the widest drawn. The rays were drawn in the unstretched variables (the stretch moves
  // none across the stop), and change to the stretched ones for the trial that has it.
  std::vector<double> stretches{0.0};
  if (out.input.pupil_angle) {
    if (std::isnan(options.fit_rim_stretch))
      stretches = {0.0, kAutoRimStretch};
    else
      stretches = {options.fit_rim_stretch};
  }
  double rim = 0;
  for (std::size_t r : passing) rim = std::max(rim, std::hypot(rays[r].in[0], rays[r].in[1]));
  // The trials are independent (each its own copy of the lens and, stretched, of the rays), so
  // they run at once on as many threads; the choice below is made in their order, so the result
  // does not depend on the threads.
  std::vector<CompiledLens> trials(stretches.size(), out);
  std::vector<double> residuals(stretches.size(), NAN);
  parallel_chunks(stretches.size(), hardware_threads(), 1, 1, [&](std::size_t begin, std::size_t end) {
    for (std::size_t k = begin; k < end; ++k) {
      CompiledLens& trial = trials[k];
      std::vector<TrainingRay> stretched;
      if (stretches[k] > 0 && rim > 0) {
        trial.input.rim_mm = kDomainMargin * rim;
        trial.input.rim_stretch = stretches[k];
        stretched = rays;
        for (TrainingRay& r : stretched) trial.input.stretch(r.in.data());
      }
      residuals[k] = solve_fit(stretched.empty() ? rays : stretched, passing, lens, traced, first_aperture, options,
                               rotational, trial);
    }
  });
  // The first trial is taken; the stretched one of `auto` only where it is better by the margin
  // above (NaN never is).
  double residual2 = INFINITY;
  for (std::size_t k = 0; k < stretches.size(); ++k) {
    const double needed = k > 0 ? kAutoRimGain * kAutoRimGain * residual2 : residual2;
    if (!(residuals[k] >= needed)) {
      residual2 = residuals[k];
      out = std::move(trials[k]);
    }
  }
  out.fit.train_rays = passing.size();
  out.fit.traced_rays = rays.size();
  out.fit.train_rms_um = 1000.0 * std::sqrt(residual2 / static_cast<double>(passing.size()));
  out.fit.symmetric = rotational;
  out.fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace polyopt
