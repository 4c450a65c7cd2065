#include "compile/sampling.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "base/error.h"
#include "compile/prescription.h"
#include "compile/ray_aiming.h"

namespace polyopt {

SparsePoly derivative(const SparsePoly& p, int var) {
  SparsePoly d;
  d.num_vars = p.num_vars;
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    const std::uint8_t* e = p.term_exponents(t);
    if (e[var] == 0 || p.coefficients[t] == 0) continue;
    d.coefficients.push_back(p.coefficients[t] * e[var]);
    for (int v = 0; v < p.num_vars; ++v) d.exponents.push_back(static_cast<std::uint8_t>(e[v] - (v == var)));
  }
  return d;
}

std::string describe(SampleStatus status, int surface) {
  switch (status) {
    case SampleStatus::converged: return "converged";
    case SampleStatus::no_convergence: return "no-convergence";
    case SampleStatus::rim: return fmt::format("rim {}", surface);
    case SampleStatus::total_internal_reflection: return fmt::format("tir {}", surface);
    case SampleStatus::miss: return fmt::format("miss {}", surface);
  }
  return "?";
}

namespace {

// Newton stops when every residual (sensor and stop positions) is below this,
// mm: far below the polynomials' own error (~0.1-1 um), far above double
// round-off on mm-sized values.
constexpr double kTolerance_mm = 1e-8;
constexpr int kMaxIterations = 30;

void check_sample_inputs(const double sensor[2], const double stop_uv[2], double lambda_nm, double stop_scale) {
  if (!std::isfinite(sensor[0]) || !std::isfinite(sensor[1]))
    throw Error("sample_aperture", fmt::format("sensor point ({}, {}) mm is not finite", sensor[0], sensor[1]));
  if (!(stop_uv[0] * stop_uv[0] + stop_uv[1] * stop_uv[1] <= 1.0))
    throw Error("sample_aperture", fmt::format("stop point ({}, {}) is outside the unit disc (u^2 "
                                               "+ v^2 must be <= 1)",
                                               stop_uv[0], stop_uv[1]));
  if (!std::isfinite(lambda_nm) || lambda_nm <= 0)
    throw Error("sample_aperture", fmt::format("wavelength {} nm is not a positive number", lambda_nm));
  if (!(stop_scale > 0 && stop_scale <= 1))
    throw Error("sample_aperture", fmt::format("stop scale {} is not in (0, 1]", stop_scale));
}

bool valid_direction(double dx, double dy) { return std::isfinite(dx) && std::isfinite(dy) && dx * dx + dy * dy < 1.0; }

/// Damped Newton on F(z) = 0, z in R^N: the full step when it lowers |F|^2,
/// halved until it does (at most 12 times) otherwise, and never to a z that
/// `admissible` rejects (directions with dx^2 + dy^2 >= 1, where no ray
/// exists). Returns the steps taken, or -1 when it fails.
template <int N, class Residual, class Jacobian, class Admissible>
int damped_newton(Eigen::Matrix<double, N, 1>& z, const Residual& residual, const Jacobian& jacobian,
                  const Admissible& admissible) {
  using Vec = Eigen::Matrix<double, N, 1>;
  Vec f = residual(z);
  for (int it = 0; it <= kMaxIterations; ++it) {
    if (!f.allFinite()) return -1;
    if (f.cwiseAbs().maxCoeff() < kTolerance_mm) return it;
    if (it == kMaxIterations) break;
    const Eigen::Matrix<double, N, N> j = jacobian(z);
    const Eigen::PartialPivLU<Eigen::Matrix<double, N, N>> lu(j);
    const double det = lu.determinant();
    if (!(std::abs(det) > 0) || !std::isfinite(det)) return -1;
    const Vec step = -lu.solve(f);
    const double merit = f.squaredNorm();
    double alpha = 1;
    bool accepted = false;
    for (int halving = 0; halving < 12; ++halving, alpha *= 0.5) {
      const Vec trial = z + alpha * step;
      if (!admissible(trial)) continue;
      const Vec ft = residual(trial);
      if (ft.allFinite() && ft.squaredNorm() < (1 - 1e-4 * alpha) * merit) {
        z = trial;
        f = ft;
        accepted = true;
        break;
      }
    }
    if (!accepted) return -1;
  }
  return -1;
}

}  // namespace

std::size_t ApertureSampler::slot_of(const std::uint8_t* e, int num_vars) {
  const std::vector<std::uint8_t> key(e, e + num_vars);
  const auto found = slot_index_.find(key);
  if (found != slot_index_.end()) return found->second;
  // A new monomial: its parent has one less of the first variable it contains.
  int var = -1;
  for (int v = 0; v < num_vars && var < 0; ++v)
    if (e[v] > 0) var = v;
  if (var < 0) {  // the constant 1
    slot_index_[key] = parent_.size();
    parent_.push_back(0), var_.push_back(0);
    return parent_.size() - 1;
  }
  std::vector<std::uint8_t> lower = key;
  --lower[var];
  const std::size_t parent = slot_of(lower.data(), num_vars);
  slot_index_[key] = parent_.size();
  parent_.push_back(static_cast<std::uint32_t>(parent)), var_.push_back(static_cast<std::uint8_t>(var));
  return parent_.size() - 1;
}

ApertureSampler::Dot ApertureSampler::dot(const SparsePoly& p) {
  Dot d;
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    if (p.coefficients[t] == 0) continue;
    d.slot.push_back(static_cast<std::uint32_t>(slot_of(p.term_exponents(t), p.num_vars)));
    d.coefficient.push_back(p.coefficients[t]);
  }
  return d;
}

ApertureSampler::Differentiated ApertureSampler::differentiate(const SparsePoly& p) {
  Differentiated d;
  d.p = dot(p);
  for (int v = 0; v < 4; ++v) d.d[v] = dot(derivative(p, v));
  return d;
}

void ApertureSampler::fill_monomials(const double* in, double* m) const {
  m[0] = 1;
  for (std::size_t k = 1; k < parent_.size(); ++k) m[k] = m[parent_[k]] * in[var_[k]];
}

ApertureSampler::ApertureSampler(const CompiledLens& compiled) : compiled_(compiled) {
  bool found = false;
  for (std::size_t a = 0; a < compiled.apertures.size(); ++a)
    if (compiled.apertures[a].stop) {
      stop_ = a;
      found = true;
    }
  if (!found)
    throw Error(compiled.name,
                "aperture sampling needs the aperture stop (a surface with "
                "\"stop\": true) among the "
                "compiled apertures; the lens has none (or it was pruned)");
  stop_radius_ = compiled.apertures[stop_].radius;
  const std::uint8_t one[5] = {0, 0, 0, 0, 0};
  slot_of(one, compiled.num_vars);  // slot 0 is the constant
  for (int k = 0; k < 4; ++k) main_[k] = differentiate(compiled.main[k]);
  stop_xy_[0] = differentiate(compiled.apertures[stop_].x);
  stop_xy_[1] = differentiate(compiled.apertures[stop_].y);
}

bool ApertureSampler::passes_rims(const double* in, SampleStatus& status, int& surface) const {
  for (std::size_t a = 0; a < compiled_.apertures.size(); ++a) {
    const Aperture& ap = compiled_.apertures[a];
    // The stop's rim is met by construction (the stop point is inside the scaled stop), but a
    // central obscuration of the stop still blocks the stop points inside it.
    if (a == stop_ && ap.obscuration == 0) continue;
    const double ax = ap.x.evaluate(in), ay = ap.y.evaluate(in), r2 = ax * ax + ay * ay;
    if (!(a == stop_ ? r2 >= ap.obscuration * ap.obscuration : ap.passes(r2))) {
      status = SampleStatus::rim;
      surface = ap.surface;
      return false;
    }
  }
  return true;
}

namespace {

/// The transmittance without the Lambertian cosine a --lambert compile folds
/// into it: the weight has its own cosine (docs/sampling.md).
double fresnel_transmittance(const CompiledLens& c, const double* in, double out_dx, double out_dy) {
  const double t = c.modulation.evaluate(in);
  return c.lambert ? t / std::sqrt(std::max(1e-300, 1 - out_dx * out_dx - out_dy * out_dy)) : t;
}

}  // namespace

ApertureSample ApertureSampler::sample(const double sensor[2], const double stop_uv[2], double lambda_nm,
                                       double stop_scale) const {
  check_sample_inputs(sensor, stop_uv, lambda_nm, stop_scale);
  ApertureSample s;
  std::vector<double> monomials(parent_.size());
  double* m = monomials.data();
  const double r = stop_radius_ * stop_scale;
  const double target_u = stop_uv[0] * r, target_v = stop_uv[1] * r;
  const double dl = lambda_nm - compiled_.wavelength_nm;

  if (compiled_.reverse) {
    // The input is the sensor ray: only its direction is unknown, 2 x 2.
    using Vec = Eigen::Vector2d;
    auto input = [&](const Vec& z, double* in) {
      in[0] = sensor[0], in[1] = sensor[1], in[2] = z[0], in[3] = z[1], in[4] = dl;
    };
    auto residual = [&](const Vec& z) {
      double in[5];
      input(z, in);
      fill_monomials(in, m);
      return Vec(stop_xy_[0].p(m) - target_u, stop_xy_[1].p(m) - target_v);
    };
    auto jacobian = [&](const Vec& z) {
      double in[5];
      input(z, in);
      fill_monomials(in, m);
      Eigen::Matrix2d j;
      for (int e = 0; e < 2; ++e)
        for (int k = 0; k < 2; ++k) j(e, k) = stop_xy_[e].d[2 + k](m);
      return j;
    };
    auto admissible = [](const Vec& z) { return valid_direction(z[0], z[1]); };
    // The paraxial guess: the solution of the linear part of the system (its
    // first-order optics).
    Vec z(0, 0);
    {
      const Eigen::Matrix2d j0 = jacobian(z);
      const Vec guess = z - j0.partialPivLu().solve(residual(z));
      if (guess.allFinite() && admissible(guess)) z = guess;
    }
    const int it = damped_newton<2>(z, residual, jacobian, admissible);
    double in[5];
    input(z, in);
    fill_monomials(in, m);
    s.ray = {sensor[0], sensor[1], z[0], z[1]};
    s.iterations = std::max(it, 0);
    if (it < 0) return s;
    if (!passes_rims(in, s.status, s.surface)) return s;
    const double det = jacobian(z).determinant();
    const double out_dx = main_[2].p(m), out_dy = main_[3].p(m);
    s.weight = M_PI * fresnel_transmittance(compiled_, in, out_dx, out_dy) * r * r / std::abs(det);
    s.status = SampleStatus::converged;
    s.valid = std::isfinite(s.weight);
    if (!s.valid) s.status = SampleStatus::no_convergence, s.weight = 0;
    return s;
  }

  // Forward: the whole object-side ray is unknown; sensor position and stop
  // position, 4 x 4.
  using Vec = Eigen::Vector4d;
  auto input = [&](const Vec& z, double* in) {
    for (int k = 0; k < 4; ++k) in[k] = z[k];
    in[4] = dl;
  };
  auto residual = [&](const Vec& z) {
    double in[5];
    input(z, in);
    fill_monomials(in, m);
    return Vec(main_[0].p(m) - sensor[0], main_[1].p(m) - sensor[1], stop_xy_[0].p(m) - target_u,
               stop_xy_[1].p(m) - target_v);
  };
  auto jacobian = [&](const Vec& z) {
    double in[5];
    input(z, in);
    fill_monomials(in, m);
    Eigen::Matrix4d j;
    for (int k = 0; k < 4; ++k) {
      j(0, k) = main_[0].d[k](m);
      j(1, k) = main_[1].d[k](m);
      j(2, k) = stop_xy_[0].d[k](m);
      j(3, k) = stop_xy_[1].d[k](m);
    }
    return j;
  };
  // A direction; in a fit's pupil and angle variables, an angle below 90 degrees.
  const bool angles = compiled_.input.pupil_angle;
  auto admissible = [angles](const Vec& z) {
    return angles ? z.allFinite() && z[2] * z[2] + z[3] * z[3] < M_PI * M_PI / 4 : valid_direction(z[2], z[3]);
  };
  Vec z = Vec::Zero();
  {
    const Vec guess = z - jacobian(z).partialPivLu().solve(residual(z));
    if (guess.allFinite() && admissible(guess)) z = guess;
  }
  const int it = damped_newton<4>(z, residual, jacobian, admissible);
  double in[5];
  input(z, in);
  fill_monomials(in, m);
  // Newton ran in the polynomials' variables: the ray that has them.
  double ray[4] = {z[0], z[1], z[2], z[3]};
  compiled_.input.to_ray(ray);
  s.ray = {ray[0], ray[1], ray[2], ray[3]};
  s.iterations = std::max(it, 0);
  if (it < 0) return s;
  if (!passes_rims(in, s.status, s.surface)) return s;
  // d(dx_s, dy_s)/d(u, v) = K J^-1 [0 0; 0 0; r 0; 0 r], K the sensor
  // direction's row derivatives.
  const Eigen::Matrix4d j = jacobian(z);
  Eigen::Matrix<double, 4, 2> rhs = Eigen::Matrix<double, 4, 2>::Zero();
  rhs(2, 0) = r;
  rhs(3, 1) = r;
  const Eigen::Matrix<double, 4, 2> din_duv = j.partialPivLu().solve(rhs);
  Eigen::Matrix<double, 2, 4> k;
  for (int c = 0; c < 4; ++c) k(0, c) = main_[2].d[c](m), k(1, c) = main_[3].d[c](m);
  const double det = (k * din_duv).determinant();
  const double out_dx = main_[2].p(m), out_dy = main_[3].p(m);
  s.weight = M_PI * fresnel_transmittance(compiled_, in, out_dx, out_dy) * std::abs(det);
  s.status = SampleStatus::converged;
  s.valid = std::isfinite(s.weight) && valid_direction(out_dx, out_dy);
  if (!s.valid) s.status = SampleStatus::no_convergence, s.weight = 0;
  return s;
}

LightSample ApertureSampler::trace_light(const double object[2], double object_distance_mm, const double stop_uv[2],
                                         double lambda_nm, double stop_scale) const {
  const double origin[2] = {0, 0};
  check_sample_inputs(origin, stop_uv, lambda_nm, stop_scale);
  if (compiled_.reverse)
    throw Error("trace_light",
                "light tracing starts on the object side: it needs a forward "
                "lens (compiled without --reverse)");
  if (!std::isfinite(object[0]) || !std::isfinite(object[1]) || !(object_distance_mm >= 0))
    throw Error("trace_light", fmt::format("object ({}, {}) at {} mm is not a finite point or direction", object[0],
                                           object[1], object_distance_mm));
  const bool at_infinity = object_distance_mm == 0;
  if (at_infinity && !valid_direction(object[0], object[1]))
    throw Error("trace_light", fmt::format("direction ({}, {}) has dx^2 + dy^2 >= 1", object[0], object[1]));
  LightSample s;
  std::vector<double> monomials(parent_.size());
  double* m = monomials.data();
  const double r = stop_radius_ * stop_scale;
  const double target_u = stop_uv[0] * r, target_v = stop_uv[1] * r;
  const double dl = lambda_nm - compiled_.wavelength_nm;
  using Vec = Eigen::Vector2d;
  // The ray from the object point to (x, y) on the first vertex plane, and
  // d(dx, dy)/d(x, y).
  // The polynomials' variables of that ray, in place, and their derivatives by
  // the ray's: a fit's pupil and angle variables (InputVariables), by central
  // differences (Newton needs only a good direction), else the ray itself.
  auto to_variables = [&](double* in, Eigen::Matrix<double, 4, 2>* dinput) {
    if (!compiled_.input.pupil_angle) return;
    if (dinput) {
      Eigen::Matrix4d dv;
      for (int k = 0; k < 4; ++k) {
        const double h = 1e-7 * std::max(1.0, std::abs(in[k]));
        double hi[4] = {in[0], in[1], in[2], in[3]}, lo[4] = {in[0], in[1], in[2], in[3]};
        hi[k] += h;
        lo[k] -= h;
        compiled_.input.apply(hi);
        compiled_.input.apply(lo);
        for (int e = 0; e < 4; ++e) dv(e, k) = (hi[e] - lo[e]) / (2 * h);
      }
      *dinput = dv * *dinput;
    }
    compiled_.input.apply(in);
  };
  auto input = [&](const Vec& z, double* in, Eigen::Matrix<double, 4, 2>* dinput) {
    in[0] = z[0], in[1] = z[1], in[4] = dl;
    if (at_infinity) {
      in[2] = object[0], in[3] = object[1];
      if (dinput) *dinput << 1, 0, 0, 1, 0, 0, 0, 0;
      return to_variables(in, dinput);
    }
    const double rx = z[0] - object[0], ry = z[1] - object[1], d = object_distance_mm;
    const double n = std::sqrt(rx * rx + ry * ry + d * d), n3 = n * n * n;
    in[2] = rx / n, in[3] = ry / n;
    if (dinput) *dinput << 1, 0, 0, 1, 1 / n - rx * rx / n3, -rx * ry / n3, -rx * ry / n3, 1 / n - ry * ry / n3;
    to_variables(in, dinput);
  };
  auto residual = [&](const Vec& z) {
    double in[5];
    input(z, in, nullptr);
    fill_monomials(in, m);
    return Vec(stop_xy_[0].p(m) - target_u, stop_xy_[1].p(m) - target_v);
  };
  auto jacobian = [&](const Vec& z) {
    double in[5];
    Eigen::Matrix<double, 4, 2> dinput;
    input(z, in, &dinput);
    fill_monomials(in, m);
    Eigen::Matrix<double, 2, 4> ds;
    for (int e = 0; e < 2; ++e)
      for (int k = 0; k < 4; ++k) ds(e, k) = stop_xy_[e].d[k](m);
    return Eigen::Matrix2d(ds * dinput);
  };
  auto admissible = [](const Vec& z) { return z.allFinite(); };
  Vec z(0, 0);
  {
    const Vec guess = z - jacobian(z).partialPivLu().solve(residual(z));
    if (guess.allFinite()) z = guess;
  }
  const int it = damped_newton<2>(z, residual, jacobian, admissible);
  double in[5];
  input(z, in, nullptr);
  fill_monomials(in, m);
  double ray[4] = {in[0], in[1], in[2], in[3]};
  compiled_.input.to_ray(ray);
  s.ray = {ray[0], ray[1], ray[2], ray[3]};
  s.iterations = std::max(it, 0);
  if (it < 0) return s;
  if (!passes_rims(in, s.status, s.surface)) return s;
  s.sensor = {main_[0].p(m), main_[1].p(m)};
  const double out_dx = main_[2].p(m), out_dy = main_[3].p(m);
  const double t = fresnel_transmittance(compiled_, in, out_dx, out_dy);
  // Area on the first vertex plane per (u, v), r^2 / |det J|, times the beam's
  // cosine (infinity) or the solid angle the area subtends at the object, cos /
  // distance^2.
  const double area = r * r / std::abs(jacobian(z).determinant());
  double density;
  if (at_infinity) {
    density = std::sqrt(1 - in[2] * in[2] - in[3] * in[3]);
  } else {
    const double rx = z[0] - object[0], ry = z[1] - object[1], d = object_distance_mm;
    const double n = std::sqrt(rx * rx + ry * ry + d * d);
    density = d / (n * n * n);
  }
  s.weight = M_PI * t * area * density;
  s.valid = std::isfinite(s.weight) && std::isfinite(s.sensor[0]) && valid_direction(out_dx, out_dy);
  s.status = s.valid ? SampleStatus::converged : SampleStatus::no_convergence;
  if (!s.valid) s.weight = 0;
  return s;
}

ApertureSample sample_aperture(const CompiledLens& compiled, const double sensor[2], const double stop_uv[2],
                               double lambda_nm, double stop_scale) {
  return ApertureSampler(compiled).sample(sensor, stop_uv, lambda_nm, stop_scale);
}

// --- The exact reference
// ---------------------------------------------------------------------

ExactApertureSampler::ExactApertureSampler(const Lens& lens, const CompiledLens& compiled)
    : forward_(lens), reverse_(compiled.reverse) {
  for (const Surface& s : lens.surfaces)
    if (s.reflect)
      throw Error(lens.name,
                  "exact aperture sampling traces from the sensor "
                  "back: it needs a lens without mirrors");
  from_sensor_ = reversed_lens(lens, compiled.image_distance_mm);
  forward_options_.image_distance_mm = compiled.image_distance_mm;
  bool found = false;
  for (std::size_t i = 0; i < from_sensor_.surfaces.size(); ++i)
    if (from_sensor_.surfaces[i].stop) stop_surface_ = i, found = true;
  if (!found)
    throw Error(lens.name,
                "aperture sampling needs an aperture stop (a "
                "surface with \"stop\": true)");
  stop_radius_ = from_sensor_.surfaces[stop_surface_].semi_diameter;
  for (std::size_t i = 0; i < stop_surface_; ++i) sensor_to_stop_mm_ += from_sensor_.surfaces[i].thickness;
}

ApertureSample ExactApertureSampler::sample(const double sensor[2], const double stop_uv[2], double lambda_nm,
                                            double stop_scale) const {
  check_sample_inputs(sensor, stop_uv, lambda_nm, stop_scale);
  ApertureSample s;
  Lens traced = from_sensor_;
  traced.wavelength_nm = lambda_nm;
  const double r = stop_radius_ * stop_scale;
  traced.surfaces[stop_surface_].semi_diameter = r;
  const StopTracer stop(traced);
  auto make = [&](double dx, double dy) {
    RayIn ray;
    ray.x = sensor[0], ray.y = sensor[1], ray.dx = dx, ray.dy = dy, ray.lambda_nm = lambda_nm;
    return ray;
  };
  // The chief ray first, from the direction toward the stop's vertex (the
  // aiming needs a ray that reaches the stop to start from), then walked out to
  // the stop point, as the standard ray set aims.
  const double to_stop = sensor_to_stop_mm_;
  const double norm = std::sqrt(sensor[0] * sensor[0] + sensor[1] * sensor[1] + to_stop * to_stop);
  double dx = -sensor[0] / norm, dy = -sensor[1] / norm;
  if (!aim(stop, make, 0, 0, dx, dy) || !aim_from_centre(stop, make, stop_uv[0] * r, stop_uv[1] * r, dx, dy, 4)) {
    s.ray = {sensor[0], sensor[1], dx, dy};
    return s;
  }
  TraceOptions options;
  options.image_distance_mm = 0;
  const TraceResult out = trace_exact(traced, make(dx, dy), options);
  const std::size_t n = forward_.surfaces.size();
  // Surfaces by their prescription index (the traced order of a reverse lens is
  // the reversed one).
  const int surface = reverse_ || out.surface < 1 ? out.surface : static_cast<int>(n) - out.surface;
  s.ray = reverse_
              ? std::array<double, 4>{sensor[0], sensor[1], dx, dy}
              : std::array<double, 4>{out.x, out.y, 0.0 - out.dx, 0.0 - out.dy};  // z mirrored back, travel reversed
  s.iterations = 0;
  if (!out.valid()) {
    s.surface = surface;
    s.status = out.reason == BlockReason::total_internal_reflection ? SampleStatus::total_internal_reflection
               : out.reason == BlockReason::rim || out.reason == BlockReason::stop ? SampleStatus::rim
                                                                                   : SampleStatus::miss;
    return s;
  }
  // |det d(dx, dy)/d(u, v)| = r^2 / |det d(stop)/d(dx, dy)|, central
  // differences.
  const double h = 1e-6;
  const auto px = stop(make(dx + h, dy)), mx = stop(make(dx - h, dy));
  const auto py = stop(make(dx, dy + h)), my = stop(make(dx, dy - h));
  const double a = (px[0] - mx[0]) / (2 * h), b = (py[0] - my[0]) / (2 * h);
  const double c = (px[1] - mx[1]) / (2 * h), d = (py[1] - my[1]) / (2 * h);
  s.weight = M_PI * out.transmittance * r * r / std::abs(a * d - b * c);
  s.valid = std::isfinite(s.weight);
  s.status = s.valid ? SampleStatus::converged : SampleStatus::no_convergence;
  if (!s.valid) s.weight = 0;
  return s;
}

LightSample ExactApertureSampler::trace_light(const double object[2], double object_distance_mm,
                                              const double stop_uv[2], double lambda_nm, double stop_scale) const {
  const double origin[2] = {0, 0};
  check_sample_inputs(origin, stop_uv, lambda_nm, stop_scale);
  if (!std::isfinite(object[0]) || !std::isfinite(object[1]) || !(object_distance_mm >= 0))
    throw Error("trace_light", fmt::format("object ({}, {}) at {} mm is not a finite point or direction", object[0],
                                           object[1], object_distance_mm));
  const bool at_infinity = object_distance_mm == 0;
  if (at_infinity && !(object[0] * object[0] + object[1] * object[1] < 1))
    throw Error("trace_light", fmt::format("direction ({}, {}) has dx^2 + dy^2 >= 1", object[0], object[1]));
  LightSample s;
  Lens traced = forward_;
  traced.wavelength_nm = lambda_nm;
  std::size_t stop_surface = 0;
  for (std::size_t i = 0; i < traced.surfaces.size(); ++i)
    if (traced.surfaces[i].stop) stop_surface = i;
  const double r = traced.surfaces[stop_surface].semi_diameter * stop_scale;
  traced.surfaces[stop_surface].semi_diameter = r;
  const StopTracer stop(traced);
  // The ray through (x, y) on the first vertex plane: from the object point, or of the beam.
  auto make = [&](double x, double y) {
    RayIn ray;
    ray.x = x, ray.y = y, ray.lambda_nm = lambda_nm;
    if (at_infinity) {
      ray.dx = object[0], ray.dy = object[1];
    } else {
      const double rx = x - object[0], ry = y - object[1], n = std::hypot(rx, ry, object_distance_mm);
      ray.dx = rx / n, ray.dy = ry / n;
    }
    return ray;
  };
  double x = 0, y = 0;
  if (!aim(stop, make, 0, 0, x, y) || !aim_from_centre(stop, make, stop_uv[0] * r, stop_uv[1] * r, x, y, 4)) {
    const RayIn ray = make(x, y);
    s.ray = {ray.x, ray.y, ray.dx, ray.dy};
    return s;
  }
  const RayIn ray = make(x, y);
  s.ray = {ray.x, ray.y, ray.dx, ray.dy};
  const TraceResult out = trace_exact(traced, ray, forward_options_);
  if (!out.valid()) {
    s.surface = out.surface;
    s.status = out.reason == BlockReason::total_internal_reflection ? SampleStatus::total_internal_reflection
               : out.reason == BlockReason::rim || out.reason == BlockReason::stop ? SampleStatus::rim
                                                                                   : SampleStatus::miss;
    return s;
  }
  s.sensor = {out.x, out.y};
  // Area on the first vertex plane per (u, v), r^2 / |det d(stop)/d(x, y)| (central
  // differences), times the beam's cosine or the solid angle density at the object, as the
  // polynomial trace_light (docs/sampling.md).
  const double h = 1e-5;
  const auto px = stop(make(x + h, y)), mx = stop(make(x - h, y));
  const auto py = stop(make(x, y + h)), my = stop(make(x, y - h));
  const double a = (px[0] - mx[0]) / (2 * h), b = (py[0] - my[0]) / (2 * h);
  const double c = (px[1] - mx[1]) / (2 * h), d = (py[1] - my[1]) / (2 * h);
  const double area = r * r / std::abs(a * d - b * c);
  double density;
  if (at_infinity) {
    density = std::sqrt(1 - ray.dx * ray.dx - ray.dy * ray.dy);
  } else {
    const double n = std::hypot(x - object[0], y - object[1], object_distance_mm);
    density = object_distance_mm / (n * n * n);
  }
  s.weight = M_PI * out.transmittance * area * density;
  s.valid = std::isfinite(s.weight);
  s.status = s.valid ? SampleStatus::converged : SampleStatus::no_convergence;
  if (!s.valid) s.weight = 0;
  return s;
}

double ExactApertureSampler::brute_force_irradiance(const double sensor[2], double lambda_nm, double stop_scale,
                                                    int n) const {
  Lens traced = from_sensor_;
  traced.wavelength_nm = lambda_nm;
  traced.surfaces[stop_surface_].semi_diameter = stop_radius_ * stop_scale;
  TraceOptions options;
  options.image_distance_mm = 0;
  auto transmittance = [&](double dx, double dy) {
    if (!(dx * dx + dy * dy < 1)) return 0.0;
    RayIn ray;
    ray.x = sensor[0], ray.y = sensor[1], ray.dx = dx, ray.dy = dy, ray.lambda_nm = lambda_nm;
    const TraceResult out = trace_exact(traced, ray, options);
    return out.valid() ? out.transmittance : 0.0;
  };
  // A coarse pass over all directions finds the box of those that pass; the
  // fine grid covers it with a margin of two coarse cells (the beam is one
  // connected patch of directions).
  constexpr int kCoarse = 96;
  const double coarse = 2.0 / kCoarse;
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
  for (int i = 0; i < kCoarse; ++i)
    for (int j = 0; j < kCoarse; ++j) {
      const double dx = -1 + (i + 0.5) * coarse, dy = -1 + (j + 0.5) * coarse;
      if (transmittance(dx, dy) > 0)
        lo[0] = std::min(lo[0], dx), hi[0] = std::max(hi[0], dx), lo[1] = std::min(lo[1], dy),
        hi[1] = std::max(hi[1], dy);
    }
  if (!(lo[0] <= hi[0])) return 0;
  for (int k = 0; k < 2; ++k) lo[k] -= 2 * coarse, hi[k] += 2 * coarse;
  const double cx = (hi[0] - lo[0]) / n, cy = (hi[1] - lo[1]) / n;
  double sum = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) sum += transmittance(lo[0] + (i + 0.5) * cx, lo[1] + (j + 0.5) * cy);
  return sum * cx * cy;
}

double stop_scale_for_fstop(const CompiledLens& compiled, double fstop, const std::string& where) {
  const double design = compiled.paraxial.y.f_number;
  if (!std::isfinite(design) || design <= 0)
    throw Error(where,
                "the lens's own f-number is unknown (no paraxial data, "
                "e.g. a loaded blob): --fstop needs the prescription");
  if (!std::isfinite(fstop) || fstop < design * (1 - 1e-9))
    throw Error(where, fmt::format("f-number {} is faster than the lens's own "
                                   "f/{:.3g}: stopping down only makes it "
                                   "larger",
                                   fstop, design));
  return std::min(1.0, design / fstop);
}

}  // namespace polyopt
