// Ray aiming, as lens-design programs do it: find the ray of a given field that crosses the real
// aperture stop at a given point. Used by the standard ray set (validation) and by the training
// rays of a fit.
#pragma once

#include <algorithm>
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
/// aimed at the stop centre (rims ignored), lands on the image point (hx, hy),
/// `image_distance_mm` after the last vertex. Found by continuation from the axis: the image
/// point walks out from the centre in steps (halved where Newton fails), and at each step Newton
/// solves for the beam's angle vector (its angle from the axis toward its azimuth, which covers
/// the field evenly up to 90 deg where slopes diverge), seeded by extrapolating the steps before
/// and aiming the chief ray from the last one's aim (a fisheye's chief ray at 80 deg crosses the
/// first vertex plane several pupil diameters off the axis, where no paraxial guess reaches).
/// `chief_aim`, when given, receives the chief ray's (x, y) on the first vertex plane. Returns
/// false when no chief ray reaches the point: it lies outside the image the lens forms (a
/// fisheye's circle on a rectangular sensor).
bool field_direction(const Lens& lens, const StopTracer& stop, double efl_x, double efl_y, double hx, double hy,
                     double lambda_nm, double image_distance_mm, double& dx, double& dy,
                     std::array<double, 2>* chief_aim = nullptr);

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

/// aim() by continuation in a parameter: the rays make_at(t, u, v) change with t from 0, where
/// (u, v) aims at (sx, sy), to 1, where the solution is wanted; t walks from 0 to 1 in steps,
/// each aimed from the last, halved where Newton fails (down to 1/4096). For field points beyond
/// the reach of a first guess: a fisheye's chief ray at 85 deg crosses the first vertex plane
/// several pupil diameters from where the paraxial entrance pupil puts it.
template <class MakeRayAt>
bool aim_by_continuation(const StopTracer& stop, const MakeRayAt& make_at, double sx, double sy, double& u, double& v) {
  double t = 0, dt = 0.25;
  while (t < 1) {
    const double next = std::min(1.0, t + dt);
    double a = u, b = v;
    if (aim(
            stop, [&](double x, double y) { return make_at(next, x, y); }, sx, sy, a, b)) {
      u = a, v = b, t = next;
      dt = std::min(0.25, 2 * dt);
    } else if ((dt *= 0.5) < 1.0 / 4096) {
      return false;
    }
  }
  return true;
}

}  // namespace polyopt
