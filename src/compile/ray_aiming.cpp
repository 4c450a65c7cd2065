#include "compile/ray_aiming.h"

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

}  // namespace polyopt
