#include "compile/ray_aiming.h"

namespace polyopt {

StopTracer::StopTracer(const Lens& lens) : to_stop_(lens) {
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i)
    if (lens.surfaces[i].stop) {
      to_stop_.surfaces.resize(i + 1);
      has_stop_ = true;
      stop_radius_ = lens.surfaces[i].semi_diameter;
      break;
    }
  if (!has_stop_ && !lens.surfaces.empty()) stop_radius_ = lens.surfaces.front().semi_diameter;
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
