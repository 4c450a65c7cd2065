// Tests of ray aiming (src/compile/ray_aiming.h): the chief ray of every image point a lens forms
// is found, through the stop centre and onto the point, from the axis out to a fisheye's 90 deg.
#include "compile/ray_aiming.h"

#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <string>

#include "base/numbers.h"
#include "compile/prescription.h"
#include "compile/ray_set.h"
#include "optics/paraxial.h"

using namespace polyopt;

namespace {
std::string lens_path(const std::string& name) { return std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name; }

TraceResult trace_to_image(const Lens& lens, const RayIn& ray) {
  TraceOptions o;
  o.check_rims = false;
  o.image_distance_mm = lens.surfaces.back().thickness;
  return trace_exact(lens, ray, o);
}

/// The radius of the image the chief rays form, found independently of field_direction: the beam
/// tilted in y from the axis to 89.9 deg in steps of 0.1 deg, its chief ray aimed at the stop
/// centre from the last step's aim, the largest image height reached.
double image_circle_radius(const Lens& lens, const StopTracer& stop) {
  double u = 0, v = 0, radius = 0;
  for (int step = 1; step <= 899; ++step) {
    const double dy = std::sin(step * 0.1 * M_PI / 180);
    auto make = [&](double a, double b) { return RayIn{a, b, 0, dy, lens.wavelength_nm}; };
    if (!aim(stop, make, 0, 0, u, v)) break;
    const TraceResult t = trace_to_image(lens, make(u, v));
    if (!t.valid()) break;
    radius = std::max(radius, std::abs(t.y));
  }
  return radius;
}
}  // namespace

TEST_CASE("field_direction reaches every image point the lens forms, with its chief ray through the stop centre",
          "[ray_aiming]") {
  for (const char* name :
       {"fisheye.json", "fisheye_180.json", "double_gauss_50mm.json", "ultra_wide_20mm.json", "anamorphic_cine.json"}) {
    INFO(name);
    const Lens lens = load_lens(lens_path(name));
    const StopTracer stop(lens);
    const ParaxialData para = paraxial(lens, lens.wavelength_nm);
    const double half_w = lens.sensor_width_mm / 2, half_h = lens.sensor_height_mm / 2;
    const double half_diagonal = std::hypot(half_w, half_h);
    const bool rotational = std::string(name) != "anamorphic_cine.json";
    // Only the rotationally symmetric lenses have one image radius for every azimuth.
    const double circle = rotational ? image_circle_radius(lens, stop) : kInfinity;
    int aimed = 0, outside = 0;
    // The standard ray set's field points: along x, y and the diagonal, 10 % to 100 %.
    for (int k = 1; k <= 10; ++k) {
      const double r = k / 10.0 * half_diagonal;
      for (const std::array<double, 2>& h :
           {std::array<double, 2>{r, 0}, std::array<double, 2>{0, r},
            std::array<double, 2>{r * half_w / half_diagonal, r * half_h / half_diagonal}}) {
        if (std::abs(h[0]) > half_w + 1e-9 || std::abs(h[1]) > half_h + 1e-9) continue;
        INFO("image point " << h[0] << ", " << h[1] << " mm; image circle " << circle << " mm");
        double dx, dy;
        std::array<double, 2> chief_aim;
        const bool found = field_direction(lens, stop, para.x.efl, para.y.efl, h[0], h[1], lens.wavelength_nm,
                                           lens.surfaces.back().thickness, dx, dy, &chief_aim);
        if (r > 1.005 * circle) {
          // No chief ray reaches it: it must not be made up.
          CHECK_FALSE(found);
          ++outside;
          continue;
        }
        if (r > 0.995 * circle) continue;  // at the circle's edge either answer is right
        REQUIRE(found);
        ++aimed;
        const RayIn chief{chief_aim[0], chief_aim[1], dx, dy, lens.wavelength_nm};
        const auto at_stop = stop(chief);
        CHECK(std::hypot(at_stop[0], at_stop[1]) < 1e-8);
        const TraceResult image = trace_to_image(lens, chief);
        REQUIRE(image.valid());
        CHECK(std::hypot(image.x - h[0], image.y - h[1]) < 1e-5);
        // A rotationally symmetric lens keeps the azimuth: the beam leans toward the image point.
        if (rotational) CHECK(std::abs(dx * h[1] - dy * h[0]) < 1e-9 * r);
      }
    }
    CHECK(aimed > 0);
    if (std::string(name) == "fisheye.json") {
      // The 8 mm fisheye's circle (about 12 mm) ends inside the 36x24 frame: its outer field points
      // do not exist, the rest (to 50 % of the half diagonal, 77 deg off the axis) are aimed.
      CHECK(circle < 0.6 * half_diagonal);
      CHECK(circle > 0.5 * half_diagonal);
      CHECK(outside == 8);
      CHECK(aimed == 15);
    } else {
      CHECK(outside == 0);
      CHECK(aimed == 23);
    }
  }
}

TEST_CASE("aim_by_continuation aims a fisheye's chief ray at 85 deg from the axial ray", "[ray_aiming]") {
  const Lens lens = load_lens(lens_path("fisheye.json"));
  const StopTracer stop(lens);
  const double dy = std::sin(85 * M_PI / 180);
  auto make_at = [&](double t, double a, double b) {
    return RayIn{a, b, 0, std::sin(t * 85 * M_PI / 180), lens.wavelength_nm};
  };
  double u = 0, v = 0;  // the axial ray crosses the stop centre
  REQUIRE(aim_by_continuation(stop, make_at, 0, 0, u, v));
  const auto at_stop = stop(RayIn{u, v, 0, dy, lens.wavelength_nm});
  CHECK(std::hypot(at_stop[0], at_stop[1]) < 1e-8);
  // Far outside the first vertex's paraxial reach: the entrance pupil moves forward and out.
  const double ep = paraxial(lens, lens.wavelength_nm).y.entrance_pupil;
  CHECK(std::abs(v) > 3 * std::abs(ep * dy));
  CHECK(u == 0);
}
