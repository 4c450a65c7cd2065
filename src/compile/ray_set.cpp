#include "compile/ray_set.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include "compile/prescription.h"
#include "compile/ray_aiming.h"
#include "optics/paraxial.h"

namespace polyopt {

RaySet standard_rays(const Lens& original, const RaySetOptions& options) {
  RaySet set;
  const double image_distance =
      std::isnan(options.image_distance_mm) ? original.surfaces.back().thickness : options.image_distance_mm;
  const Lens lens = options.reverse ? reversed_lens(original, image_distance) : original;
  const StopTracer stop(lens);
  const double lambda0 = options.wavelength_nm;
  const ParaxialData para = paraxial(original, lambda0);
  const double half_w = original.sensor_width_mm / 2, half_h = original.sensor_height_mm / 2;
  const double half_diagonal = std::hypot(half_w, half_h);
  const double stop_radius = stop.stop_radius();

  // Field points: image points along x, y and the diagonal.
  struct Field {
    double hx, hy, fraction;
  };
  std::vector<Field> fields;
  for (int k = 0; k <= 10; ++k) {
    const double f = k / 10.0, r = f * half_diagonal;
    if (k == 0) {
      fields.push_back({0, 0, 0});
      continue;
    }
    if (r <= half_w + 1e-9) fields.push_back({r, 0, f});
    if (r <= half_h + 1e-9) fields.push_back({0, r, f});
    fields.push_back({r * half_w / half_diagonal, r * half_h / half_diagonal, f});
  }
  std::vector<double> wavelengths = {lambda0};
  if (options.spectral) wavelengths = {400, 475, 550, 625, 700};

  // Hexapolar pupil pattern sized to the requested count.
  const double per_field =
      std::max(7.0, static_cast<double>(options.target_rays) / (fields.size() * wavelengths.size()));
  const int rings = std::max(3, static_cast<int>(std::floor((-3 + std::sqrt(9 + 12 * (per_field - 1))) / 6)));
  std::vector<std::array<double, 2>> pupil = {{0, 0}};
  for (int ring = 1; ring <= rings; ++ring) {
    // The outer ring at 99.5 % of the stop radius: a ray exactly on the stop's edge passes or
    // not by round-off, which says nothing about the polynomials.
    const double rho = 0.995 * ring / rings;
    for (int s = 0; s < 6 * ring; ++s) {
      const double phi = 2 * M_PI * s / (6 * ring);
      pupil.push_back({rho * std::cos(phi), rho * std::sin(phi)});
    }
  }

  const double efl_x = para.x.efl, efl_y = para.y.efl;
  for (const Field& field : fields) {
    for (double lambda : wavelengths) {
      ++set.field_points;
      auto drop_field = [&] {
        ++set.dropped_field_points;
        set.dropped_fields.push_back(field.fraction);
      };
      // The ray's aiming variables (u, v) and how a ray is made from them for this field.
      double ox = 0, oy = 0;  // field parameter: direction (infinity), object point (finite) or sensor point
      std::function<RayIn(double, double)> make;
      double u = 0, v = 0;
      if (options.reverse) {
        ox = field.hx;
        oy = field.hy;
        make = [=](double a, double b) { return RayIn{ox, oy, a, b, lambda}; };
      } else if (original.object_at_infinity) {
        // The field angle whose real chief ray lands at the image point, and that ray's aim.
        double dx, dy;
        std::array<double, 2> chief_aim;
        if (!field_direction(lens, stop, efl_x, efl_y, field.hx, field.hy, lambda, image_distance, dx, dy,
                             &chief_aim)) {
          drop_field();
          continue;
        }
        u = chief_aim[0];
        v = chief_aim[1];
        make = [=](double a, double b) { return RayIn{a, b, dx, dy, lambda}; };
      } else {
        // A finite object: the object point conjugate (paraxially) to the image point.
        const double s = original.object_distance_mm;
        const double mx = para.x.magnification, my = para.y.magnification;
        ox = mx != 0 ? field.hx / mx : 0;
        oy = my != 0 ? field.hy / my : 0;
        make = [=](double a, double b) {
          const double vx = a - ox, vy = b - oy, n = std::sqrt(vx * vx + vy * vy + s * s);
          return RayIn{a, b, vx / n, vy / n, lambda};
        };
      }
      // Aim the chief ray, then each pupil ray from it.
      double cu = u, cv = v;
      if (!aim(stop, make, 0, 0, cu, cv)) {
        drop_field();
        continue;
      }
      for (const auto& p : pupil) {
        double pu = cu, pv = cv;
        ++set.pupil_rays;
        if (p[0] != 0 || p[1] != 0) {
          // Walk out from the chief ray in steps so Newton stays in the ray's domain.
          if (!aim_from_centre(stop, make, p[0] * stop_radius, p[1] * stop_radius, pu, pv)) {
            ++set.dropped_pupil_rays;
            continue;
          }
        }
        set.rays.push_back(make(pu, pv));
        set.field.push_back(field.fraction);
      }
    }
  }
  return set;
}

namespace {
void finish(ZoneErrors& z, std::vector<double>& errors, double sum_dir2) {
  z.rays = errors.size();
  if (errors.empty()) return;
  double sum2 = 0;
  for (double e : errors) sum2 += e * e;
  z.rms_position_um = std::sqrt(sum2 / errors.size());
  std::sort(errors.begin(), errors.end());
  z.max_position_um = errors.back();
  z.p99_position_um =
      errors[std::min(errors.size() - 1, static_cast<std::size_t>(std::ceil(0.99 * errors.size())) - 1)];
  z.rms_direction = std::sqrt(sum_dir2 / errors.size());
}
}  // namespace

Accuracy compare_results(const std::vector<TraceResult>& reference, const std::vector<TraceResult>& test,
                         const std::vector<double>& field) {
  Accuracy a;
  a.rays = reference.size();
  std::size_t agree = 0;
  std::vector<double> all, zone[3], inner;
  double dir_all = 0, dir_zone[3] = {0, 0, 0}, dir_inner = 0;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    const bool r = reference[i].valid(), t = test[i].valid();
    a.valid_reference += r;
    a.valid_test += t;
    agree += r == t;
    if (!(r && t)) continue;
    ++a.both_valid;
    const double e = 1000.0 * std::hypot(test[i].x - reference[i].x, test[i].y - reference[i].y);
    const double d2 = std::pow(test[i].dx - reference[i].dx, 2) + std::pow(test[i].dy - reference[i].dy, 2);
    const double te = std::abs(test[i].transmittance - reference[i].transmittance);
    const int z = field[i] < 0.5 - 1e-9 ? 0 : field[i] < 0.8 - 1e-9 ? 1 : 2;
    all.push_back(e);
    dir_all += d2;
    zone[z].push_back(e);
    dir_zone[z] += d2;
    a.all.max_transmittance = std::max(a.all.max_transmittance, te);
    a.zones[z].max_transmittance = std::max(a.zones[z].max_transmittance, te);
    if (field[i] <= 0.8 + 1e-9) {
      inner.push_back(e);
      dir_inner += d2;
      a.inner.max_transmittance = std::max(a.inner.max_transmittance, te);
    }
  }
  a.vignetting_agreement = a.rays ? static_cast<double>(agree) / a.rays : 1.0;
  finish(a.all, all, dir_all);
  for (int z = 0; z < 3; ++z) finish(a.zones[z], zone[z], dir_zone[z]);
  finish(a.inner, inner, dir_inner);
  return a;
}

}  // namespace polyopt
