// Tests of the standard ray set (src/compile/ray_set.h): what it covers and what it reports
// leaving out.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "compile/compiler.h"
#include "compile/prescription.h"
#include "compile/ray_set.h"

using namespace polyopt;

namespace {
std::string lens_path(const std::string& name) { return std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name; }

RaySet rays_of(const std::string& name) {
  const Lens lens = load_lens(lens_path(name));
  RaySetOptions o;
  o.wavelength_nm = lens.wavelength_nm;
  o.target_rays = 1000;
  return standard_rays(lens, o);
}
}  // namespace

TEST_CASE("the standard ray set accounts for every field point and pupil ray it leaves out", "[ray_set]") {
  for (const char* name : {"double_gauss_50mm.json", "fisheye.json", "fisheye_180.json", "ultra_wide_20mm.json"}) {
    INFO(name);
    const RaySet set = rays_of(name);
    CHECK(set.rays.size() == set.field.size());
    CHECK(set.dropped_fields.size() == set.dropped_field_points);
    CHECK(set.dropped_field_points < set.field_points);
    // Every pupil ray of an aimed field point is either in the set or counted as dropped.
    CHECK(set.pupil_rays - set.dropped_pupil_rays == set.rays.size());
    for (double f : set.dropped_fields) CHECK((f >= 0 && f <= 1));
  }
  // A double Gauss sees its whole field, and so does the 180 deg fisheye, out to the frame's
  // corners at 90 deg; the 8 mm fisheye's image circle (about 12 mm) ends at 55 % of the half
  // diagonal, so it loses exactly the field points beyond (60 % outwards), and must say so.
  const RaySet gauss = rays_of("double_gauss_50mm.json");
  CHECK(gauss.dropped_field_points == 0);
  CHECK(gauss.field_points == 24);
  CHECK(rays_of("fisheye_180.json").dropped_field_points == 0);
  const RaySet fisheye = rays_of("fisheye.json");
  CHECK(fisheye.dropped_field_points == 8);
  CHECK(fisheye.dropped_fields.size() == fisheye.dropped_field_points);
  for (double f : fisheye.dropped_fields) CHECK(f > 0.55);
}
