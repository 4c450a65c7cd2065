#include "plot/field_rays.h"

#include <cmath>

#include "optics/paraxial.h"

namespace polyopt::plot {

bool is_anamorphic(const Lens& lens) {
  for (const Surface& s : lens.surfaces)
    if (s.profile != Profile::rotational && s.radius != 0) return true;
  return false;
}

double full_field_mm(const Lens& lens, int axis) {
  if (!is_anamorphic(lens)) return std::hypot(lens.sensor_width_mm, lens.sensor_height_mm) / 2;
  return (axis == 0 ? lens.sensor_width_mm : lens.sensor_height_mm) / 2;
}

FieldBeam::FieldBeam(const Lens& lens, double hx, double hy, double lambda, double image_distance, bool paraxial_field)
    : stop_(std::make_shared<StopTracer>(lens)), lambda_(lambda) {
  const ParaxialData para = paraxial(lens, lambda);
  if (lens.object_at_infinity) {
    const double ep = para.y.entrance_pupil;
    double dx = 0, dy = 0;
    if (paraxial_field) {
      // Paraxially a parallel beam of slope tan(theta) is imaged at h = efl tan(theta).
      const double tx = std::isfinite(para.x.efl) ? hx / para.x.efl : 0,
                   ty = std::isfinite(para.y.efl) ? hy / para.y.efl : 0;
      const double n = std::sqrt(1 + tx * tx + ty * ty);
      dx = tx / n;
      dy = ty / n;
    } else if (!field_direction(lens, *stop_, para.x.efl, para.y.efl, hx, hy, lambda, image_distance, dx, dy)) {
      return;
    }
    make_ = [=](double a, double b) { return RayIn{a, b, dx, dy, lambda}; };
    const double ep_x = std::isfinite(para.x.entrance_pupil) ? para.x.entrance_pupil : 0;
    const double ep_y = std::isfinite(ep) ? ep : 0;
    chief_u_ = -ep_x * dx;
    chief_v_ = -ep_y * dy;
  } else {
    // A finite object: the object point conjugate (paraxially) to the image point.
    const double s = lens.object_distance_mm, mx = para.x.magnification, my = para.y.magnification;
    const double ox = mx != 0 ? hx / mx : 0, oy = my != 0 ? hy / my : 0;
    make_ = [=](double a, double b) {
      const double vx = a - ox, vy = b - oy, n = std::sqrt(vx * vx + vy * vy + s * s);
      return RayIn{a, b, vx / n, vy / n, lambda};
    };
  }
  ok_ = aim(*stop_, make_, 0, 0, chief_u_, chief_v_);
}

bool FieldBeam::ray(double px, double py, RayIn& out) const {
  if (!ok_) return false;
  double u = chief_u_, v = chief_v_;
  if ((px != 0 || py != 0) &&
      !aim_from_centre(*stop_, make_, px * stop_->stop_radius(), py * stop_->stop_radius(), u, v))
    return false;
  out = make_(u, v);
  return true;
}

}  // namespace polyopt::plot
