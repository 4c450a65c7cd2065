#include "optics/paraxial.h"

#include "optics/lens_trace.h"

#include <array>
#include <vector>

namespace polyopt {

void transfer_matrices(const Lens& lens, std::size_t count, double lambda_nm, TransferMatrix& mx, TransferMatrix& my) {
  Lens part = lens;
  part.surfaces.resize(count);
  PlaneRay<Poly4d> ray{Poly4d::variable(0, 1), Poly4d::variable(1, 1), Poly4d::variable(2, 1), Poly4d::variable(3, 1),
                       1.0};
  auto index = [lambda_nm](const OpticalMaterial& m) { return Poly4d(m.get_index(lambda_nm)); };
  auto no_rims = [](std::size_t, const Poly4d&, const Poly4d&) { return BlockReason::none; };
  Poly4d transmittance;
  int at = -1;
  trace_lens(part, ray, index, 0.0, no_rims, transmittance, at);
  auto c = [](const Poly4d& p, int var) { return p.degree() >= 1 ? p[1 + var] : 0.0; };
  mx = {c(ray.x, 0), c(ray.x, 2), c(ray.dx, 0), c(ray.dx, 2)};
  my = {c(ray.y, 1), c(ray.y, 3), c(ray.dy, 1), c(ray.dy, 3)};
}

std::size_t find_aperture_stop(const Lens& lens, double lambda_nm) {
  // One paraxial trace records, at every surface, the linear part of the ray height in the
  // input height (A) and slope (B), for both sections.
  std::vector<std::array<double, 4>> heights(lens.surfaces.size(), {0, 0, 0, 0});
  PlaneRay<Poly4d> ray{Poly4d::variable(0, 1), Poly4d::variable(1, 1), Poly4d::variable(2, 1), Poly4d::variable(3, 1),
                       1.0};
  auto index = [lambda_nm](const OpticalMaterial& m) { return Poly4d(m.get_index(lambda_nm)); };
  auto c = [](const Poly4d& p, int var) { return p.degree() >= 1 ? p[1 + var] : 0.0; };
  auto record = [&](std::size_t i, const Poly4d& x, const Poly4d& y) {
    heights[i] = {c(x, 0), c(x, 2), c(y, 1), c(y, 3)};
    return BlockReason::none;
  };
  Poly4d transmittance;
  int at = -1;
  trace_lens(lens, ray, index, 0.0, record, transmittance, at);
  // The axial marginal ray: parallel to the axis at unit height for an object at infinity, else
  // through the axial object point with unit slope (x = s u on the first vertex plane).
  std::size_t best = 0;
  double best_ratio = INFINITY;
  const double s = lens.object_distance_mm;
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const auto& h4 = heights[i];
    const double hx = lens.object_at_infinity ? h4[0] : h4[0] * s + h4[1];
    const double hy = lens.object_at_infinity ? h4[2] : h4[2] * s + h4[3];
    const double h = std::max(std::abs(hx), std::abs(hy));
    if (!(h > 0)) continue;
    const double ratio = lens.surfaces[i].semi_diameter / h;
    if (ratio < best_ratio) {
      best_ratio = ratio;
      best = i;
    }
  }
  return best;
}

std::size_t aperture_stop(const Lens& lens) {
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i)
    if (lens.surfaces[i].stop) return i;
  if (lens.limiting_rim >= 0 && static_cast<std::size_t>(lens.limiting_rim) < lens.surfaces.size())
    return static_cast<std::size_t>(lens.limiting_rim);
  return find_aperture_stop(lens, lens.wavelength_nm);
}

namespace {

SectionData section(const TransferMatrix& m, const TransferMatrix& stop, double stop_semi_diameter, const Lens& lens,
                    double dir) {
  SectionData d;
  d.matrix = m;
  if (m.C != 0.0) {
    d.efl = -1.0 / m.C;
    d.bfl = -m.A / m.C * dir;
    d.ffl = m.D / m.C;
    d.front_principal = (m.D - 1.0) / m.C;
    d.back_principal = (1.0 - m.A) / m.C * dir;
  }
  if (lens.object_at_infinity) {
    d.image_distance = d.bfl;
    d.magnification = 0.0;
  } else {
    const double s = lens.object_distance_mm;
    const double t = -(m.A * s + m.B) / (m.C * s + m.D);
    d.image_distance = t * dir;
    d.magnification = m.A + t * m.C;
  }
  if (stop.A != 0.0) {
    d.entrance_pupil = stop.B / stop.A;
    d.entrance_pupil_semi_diameter = stop_semi_diameter / std::abs(stop.A);
    if (std::isfinite(d.efl)) d.f_number = std::abs(d.efl) / (2.0 * d.entrance_pupil_semi_diameter);
  }
  return d;
}

}  // namespace

ParaxialData paraxial(const Lens& lens, double lambda_nm) {
  TransferMatrix mx, my;
  transfer_matrices(lens, lens.surfaces.size(), lambda_nm, mx, my);
  // Direction of travel after the last surface: flipped by each mirror.
  double dir = 1.0;
  for (const auto& s : lens.surfaces)
    if (s.reflect) dir = -dir;
  TransferMatrix sx, sy;
  double stop_sd = NAN;
  const std::size_t stop_index = lens.surfaces.empty() ? 0 : aperture_stop(lens);
  if (stop_index < lens.surfaces.size()) {
    transfer_matrices(lens, stop_index + 1, lambda_nm, sx, sy);
    stop_sd = lens.surfaces[stop_index].semi_diameter;
  } else {
    sx = sy = TransferMatrix{0, 0, 0, 0};
  }
  ParaxialData p;
  p.x = section(mx, sx, stop_sd, lens, dir);
  p.y = section(my, sy, stop_sd, lens, dir);
  return p;
}

}  // namespace polyopt
