#include "optics/tracer.h"

#include "optics/lens_trace.h"

namespace polyopt {

const char* to_string(BlockReason reason) {
  switch (reason) {
    case BlockReason::none: return "none";
    case BlockReason::miss: return "miss";
    case BlockReason::total_internal_reflection: return "total_internal_reflection";
    case BlockReason::rim: return "rim";
    case BlockReason::stop: return "stop";
    case BlockReason::newton: return "newton";
    case BlockReason::invalid_ray: return "invalid_ray";
  }
  return "unknown";
}

TraceResult trace_exact(const Lens& lens, const RayIn& in, const TraceOptions& options) {
  TraceResult out;
  auto blocked = [&out](BlockReason reason, int surface) {
    out = TraceResult{};
    out.reason = reason;
    out.surface = surface;
    return out;
  };
  if (!std::isfinite(in.x) || !std::isfinite(in.y) || !std::isfinite(in.dx) || !std::isfinite(in.dy) ||
      !std::isfinite(in.lambda_nm) || !(in.dx * in.dx + in.dy * in.dy < 1.0))
    return blocked(BlockReason::invalid_ray, -1);

  PlaneRay<double> ray{in.x, in.y, in.dx, in.dy, 1.0};
  const double lambda = in.lambda_nm;
  auto index = [lambda](const OpticalMaterial& m) { return m.get_index(lambda); };
  if (options.hits) options.hits->assign(lens.surfaces.size(), {NAN, NAN});
  auto rims = [&](std::size_t i, double x, double y) {
    if (options.hits) (*options.hits)[i] = {x, y};
    if (!options.check_rims) return BlockReason::none;
    const Surface& s = lens.surfaces[i];
    // The central obscuration blocks as the rim does: both are the surface's aperture.
    if (!s.within_rim(x, y) || s.obscured(x, y)) return s.stop ? BlockReason::stop : BlockReason::rim;
    return BlockReason::none;
  };
  double transmittance = 1.0;
  int at = -1;
  const BlockReason reason = trace_lens(lens, ray, index, &lambda, image_distance_of(lens, options.image_distance_mm),
                                        rims, transmittance, at);
  if (reason != BlockReason::none) return blocked(reason, at);

  out.x = ray.x;
  out.y = ray.y;
  out.dx = ray.dx;
  out.dy = ray.dy;
  out.transmittance = transmittance;
  if (options.lambert) out.transmittance *= std::sqrt(std::max(0.0, 1.0 - ray.dx * ray.dx - ray.dy * ray.dy));
  if (!std::isfinite(out.x) || !std::isfinite(out.y) || !std::isfinite(out.dx) || !std::isfinite(out.dy))
    return blocked(BlockReason::miss, static_cast<int>(lens.surfaces.size()));
  return out;
}

}  // namespace polyopt
