// Ray aiming, as lens-design programs do it: find the ray of a given field that crosses the real
// aperture stop at a given point. Used by the standard ray set (validation) and by the training
// rays of a fit.
#pragma once

#include <array>
#include <cmath>

#include "optics/surface.h"
#include "optics/tracer.h"

namespace polyopt {

/// Position on the stop plane of a ray, ignoring rims (NaN when the ray fails before it).
class StopTracer {
 public:
  explicit StopTracer(const Lens& lens);
  bool has_stop() const { return has_stop_; }
  /// The stop's semi-diameter (the first surface's when the lens has no stop).
  double stop_radius() const { return stop_radius_; }
  std::array<double, 2> operator()(const RayIn& ray) const;

 private:
  Lens to_stop_;
  bool has_stop_ = false;
  double stop_radius_ = 0;
};

/// The direction cosines (dx, dy) of the parallel beam (object at infinity) whose real chief ray,
/// aimed at the stop centre, lands on the image point (hx, hy), `image_distance_mm` after the
/// last vertex: the paraxial angle atan(-h / efl) per section, corrected by the secant method on
/// the traced image height. `entrance_pupil_mm` (first vertex to the paraxial entrance pupil)
/// seeds the aiming. Returns false when no such direction is found (dx^2 + dy^2 >= 1).
bool field_direction(const Lens& lens, const StopTracer& stop, double efl_x, double efl_y, double entrance_pupil_mm,
                     double hx, double hy, double lambda_nm, double image_distance_mm, double& dx, double& dy);

/// Solves for the aiming variables (u, v) that bring the ray make(u, v) to the stop point
/// (sx, sy), by Newton's method with a finite-difference Jacobian and damped steps, starting from
/// (u, v). Returns false when it does not converge to 1e-9 mm.
template <class MakeRay>
bool aim(const StopTracer& stop, const MakeRay& make, double sx, double sy, double& u, double& v) {
  for (int it = 0; it < 30; ++it) {
    const auto p = stop(make(u, v));
    if (std::isnan(p[0])) return false;
    const double ex = p[0] - sx, ey = p[1] - sy;
    if (std::hypot(ex, ey) < 1e-9) return true;
    const double h = 1e-6 * (1 + std::abs(u) + std::abs(v));
    const auto pu = stop(make(u + h, v)), pv = stop(make(u, v + h));
    if (std::isnan(pu[0]) || std::isnan(pv[0])) return false;
    const double a = (pu[0] - p[0]) / h, b = (pv[0] - p[0]) / h;
    const double c = (pu[1] - p[1]) / h, d = (pv[1] - p[1]) / h;
    const double det = a * d - b * c;
    if (det == 0 || !std::isfinite(det)) return false;
    const double du = (d * ex - b * ey) / det, dv = (-c * ex + a * ey) / det;
    // Damp large steps: aiming can leave the domain where the ray exists.
    const double scale = std::max(1.0, std::hypot(du, dv) / (0.25 * (1 + std::abs(u) + std::abs(v)) + 1));
    u -= du / scale;
    v -= dv / scale;
  }
  return false;
}

/// aim() walking out from (u, v), the solution for the stop centre, in `steps` equal steps toward
/// (sx, sy), so that Newton stays in the domain where the ray exists.
template <class MakeRay>
bool aim_from_centre(const StopTracer& stop, const MakeRay& make, double sx, double sy, double& u, double& v,
                     int steps = 4) {
  for (int step = 1; step <= steps; ++step)
    if (!aim(stop, make, sx * step / steps, sy * step / steps, u, v)) return false;
  return true;
}

}  // namespace polyopt
