#include "compile/ray_aiming.h"

#include <algorithm>

#include "optics/paraxial.h"

namespace polyopt {

StopTracer::StopTracer(const Lens& lens) : to_stop_(lens) {
  if (lens.surfaces.empty()) return;
  // A stop found by the rim rule may be curved: the ray is aimed at its vertex plane, which the
  // tracer reaches by a propagation of 0 after the surface.
  const std::size_t i = aperture_stop(lens);
  to_stop_.surfaces.resize(i + 1);
  has_stop_ = true;
  stop_radius_ = lens.surfaces[i].semi_diameter;
}

std::array<double, 2> StopTracer::operator()(const RayIn& ray) const {
  TraceOptions o;
  o.check_rims = false;
  o.image_distance_mm = 0.0;
  const TraceResult r = trace_exact(to_stop_, ray, o);
  if (!r.valid()) return {NAN, NAN};
  return {r.x, r.y};
}

namespace {

/// The direction cosines of the beam at the angle |w| from the axis, toward the azimuth of w.
std::array<double, 2> direction_of_angle(const std::array<double, 2>& w) {
  const double angle = std::hypot(w[0], w[1]);
  if (angle == 0) return {0.0, 0.0};
  const double s = std::sin(angle) / angle;
  return {w[0] * s, w[1] * s};
}

/// Where the real chief ray of the beam at angle vector w meets the image plane: aimed at the stop
/// centre from `aim_xy` (which becomes its aim on success), traced with rims ignored.
bool chief_image(const Lens& lens, const StopTracer& stop, const std::array<double, 2>& w, double lambda,
                 double image_distance, std::array<double, 2>& aim_xy, std::array<double, 2>& image) {
  // Just short of 90 deg: the beam must still travel toward the lens.
  if (!(std::hypot(w[0], w[1]) < 0.5 * M_PI - 1e-9)) return false;
  const auto d = direction_of_angle(w);
  auto make = [&](double a, double b) { return RayIn{a, b, d[0], d[1], lambda}; };
  double a = aim_xy[0], b = aim_xy[1];
  if (!aim(stop, make, 0, 0, a, b)) return false;
  TraceOptions o;
  o.check_rims = false;
  o.image_distance_mm = image_distance;
  const TraceResult t = trace_exact(lens, make(a, b), o);
  if (!t.valid()) return false;
  aim_xy = {a, b};
  image = {t.x, t.y};
  return true;
}

/// Damped Newton on the angle vector w (and the chief ray's aim, carried along) until the chief
/// ray lands within 1e-6 mm of `target`; the Jacobian by forward differences.
bool solve_chief(const Lens& lens, const StopTracer& stop, const std::array<double, 2>& target, double lambda,
                 double image_distance, std::array<double, 2>& w, std::array<double, 2>& aim_xy) {
  std::array<double, 2> image;
  if (!chief_image(lens, stop, w, lambda, image_distance, aim_xy, image)) return false;
  for (int it = 0; it < 40; ++it) {
    const double ex = image[0] - target[0], ey = image[1] - target[1], error = std::hypot(ex, ey);
    if (error < 1e-6) return true;
    constexpr double h = 1e-6;
    std::array<double, 2> aim_x = aim_xy, aim_y = aim_xy, image_x, image_y;
    if (!chief_image(lens, stop, {w[0] + h, w[1]}, lambda, image_distance, aim_x, image_x) ||
        !chief_image(lens, stop, {w[0], w[1] + h}, lambda, image_distance, aim_y, image_y))
      return false;
    const double a = (image_x[0] - image[0]) / h, b = (image_y[0] - image[0]) / h;
    const double c = (image_x[1] - image[1]) / h, d = (image_y[1] - image[1]) / h;
    const double det = a * d - b * c;
    if (det == 0 || !std::isfinite(det)) return false;
    double sx = (d * ex - b * ey) / det, sy = (-c * ex + a * ey) / det;
    // At most 0.1 rad a step, then halved until the image error drops.
    const double length = std::hypot(sx, sy);
    if (length > 0.1) sx *= 0.1 / length, sy *= 0.1 / length;
    bool accepted = false;
    for (int halving = 0; halving < 10 && !accepted; ++halving, sx *= 0.5, sy *= 0.5) {
      const std::array<double, 2> trial{w[0] - sx, w[1] - sy};
      std::array<double, 2> trial_aim = aim_xy, trial_image;
      if (!chief_image(lens, stop, trial, lambda, image_distance, trial_aim, trial_image)) continue;
      if (std::hypot(trial_image[0] - target[0], trial_image[1] - target[1]) < error) {
        w = trial, aim_xy = trial_aim, image = trial_image;
        accepted = true;
      }
    }
    if (!accepted) return false;
  }
  return false;
}

}  // namespace

bool field_direction(const Lens& lens, const StopTracer& stop, double efl_x, double efl_y, double hx, double hy,
                     double lambda, double image_distance, double& dx, double& dy, std::array<double, 2>* chief_aim) {
  std::array<double, 2> w{0, 0}, aim_xy{0, 0};  // on the axis: the axial ray, through the stop centre
  if (hx != 0 || hy != 0) {
    // The paraxial angle per section seeds the first step; later steps extrapolate the last two.
    const double px = std::isfinite(efl_x) && efl_x != 0 ? -1 / efl_x : 0;
    const double py = std::isfinite(efl_y) && efl_y != 0 ? -1 / efl_y : 0;
    std::array<double, 2> w_before = w;
    double t = 0, t_before = 0, dt = 0.25;
    while (t < 1) {
      const double next = std::min(1.0, t + dt);
      std::array<double, 2> guess{next * hx * px, next * hy * py};
      if (t > 0)
        for (int k = 0; k < 2; ++k) guess[k] = w[k] + (w[k] - w_before[k]) * (next - t) / (t - t_before);
      std::array<double, 2> aim_next = aim_xy;
      if (solve_chief(lens, stop, {next * hx, next * hy}, lambda, image_distance, guess, aim_next)) {
        w_before = w, t_before = t;
        w = guess, aim_xy = aim_next, t = next;
        dt = std::min(0.25, 2 * dt);
      } else if ((dt *= 0.5) < 1.0 / 4096) {
        return false;  // beyond the edge of the image the chief rays reach
      }
    }
  }
  const auto d = direction_of_angle(w);
  dx = d[0];
  dy = d[1];
  if (chief_aim) *chief_aim = aim_xy;
  return dx * dx + dy * dy < 1;
}

}  // namespace polyopt
