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
void direction_of(double angle_x, double angle_y, double& dx, double& dy) {
  const double vx = std::tan(angle_x), vy = std::tan(angle_y), n = std::sqrt(1 + vx * vx + vy * vy);
  dx = vx / n;
  dy = vy / n;
}
}  // namespace

bool field_direction(const Lens& lens, const StopTracer& stop, double efl_x, double efl_y, double ep, double hx,
                     double hy, double lambda, double image_distance, double& dx, double& dy) {
  const double tx = std::isfinite(efl_x) && efl_x != 0 ? -hx / efl_x : 0;
  const double ty = std::isfinite(efl_y) && efl_y != 0 ? -hy / efl_y : 0;
  double ax = std::atan(tx), ay = std::atan(ty);
  ep = std::isfinite(ep) ? ep : 0.0;
  auto chief_image = [&](double angle_x, double angle_y, double& ix, double& iy) {
    double cx, cy;
    direction_of(angle_x, angle_y, cx, cy);
    auto mk = [=](double a, double b) { return RayIn{a, b, cx, cy, lambda}; };
    double a = -ep * cx, b = -ep * cy;
    if (!aim(stop, mk, 0, 0, a, b)) return false;
    TraceOptions o;
    o.check_rims = false;
    o.image_distance_mm = image_distance;
    const TraceResult t = trace_exact(lens, mk(a, b), o);
    if (!t.valid()) return false;
    ix = t.x;
    iy = t.y;
    return true;
  };
  if (hx != 0 || hy != 0) {
    for (int it = 0; it < 20; ++it) {
      double ix, iy;
      if (!chief_image(ax, ay, ix, iy)) {
        ax *= 0.9;
        ay *= 0.9;
        continue;
      }
      const double ex = ix - hx, ey = iy - hy;
      if (std::hypot(ex, ey) < 1e-6) break;
      // Local slope of image height against angle, per section.
      double ix2, iy2;
      const double h = 1e-5;
      if (!chief_image(ax + (hx != 0 ? h : 0), ay + (hy != 0 ? h : 0), ix2, iy2)) break;
      if (hx != 0 && ix2 != ix) ax -= std::clamp(ex * h / (ix2 - ix), -0.2, 0.2);
      if (hy != 0 && iy2 != iy) ay -= std::clamp(ey * h / (iy2 - iy), -0.2, 0.2);
      ax = std::clamp(ax, -1.55, 1.55);
      ay = std::clamp(ay, -1.55, 1.55);
    }
  }
  direction_of(ax, ay, dx, dy);
  return dx * dx + dy * dy < 1;
}

}  // namespace polyopt
