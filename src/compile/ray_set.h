// The standard ray set that stands for "the whole lens" in validation and accuracy summaries:
// object points across the field the lens covers on its sensor, each with rays filling the
// entrance pupil, aimed at the real stop (as lens-design programs aim rays), and optionally
// wavelengths across 400-700 nm. See README "Validation" for the numbers it produces.
#pragma once

#include <vector>

#include "optics/surface.h"
#include "optics/tracer.h"

namespace polyopt {

struct RaySetOptions {
  int target_rays = 4000;          ///< approximate total number of rays
  bool spectral = false;           ///< wavelengths 400, 475, 550, 625, 700 nm instead of lambda0
  double wavelength_nm = 550;      ///< lambda0
  bool reverse = false;            ///< rays start on the sensor and travel toward the object
  double image_distance_mm = NAN;  ///< where the sensor is (NaN = the last thickness)
};

struct RaySet {
  std::vector<RayIn> rays;
  std::vector<double> field;  ///< per ray: the fraction of the half-diagonal of its image point
  /// What the set left out, so a report can say so: field points (times wavelengths) that no
  /// chief ray through the centre of the stop reaches (a fisheye's frame corners outside its image
  /// circle; ray_aiming.h, field_direction), and pupil points that could not be reached from an
  /// aimed chief ray.
  std::size_t field_points = 0, dropped_field_points = 0;
  std::size_t pupil_rays = 0, dropped_pupil_rays = 0;
  std::vector<double> dropped_fields;  ///< the field fraction of each dropped field point
};

/// Builds the ray set for `lens` (docs: field points along the sensor's x axis, y axis and
/// diagonal at 0, 10, ..., 100 % of the half-diagonal where inside the sensor; a hexapolar
/// pattern over the stop for each).
RaySet standard_rays(const Lens& lens, const RaySetOptions& options);

/// Accuracy of one set of results against a reference, over rays valid in both.
struct ZoneErrors {
  std::size_t rays = 0;
  double rms_position_um = 0, p99_position_um = 0, max_position_um = 0;
  double rms_direction = 0, max_transmittance = 0;
};

struct Accuracy {
  std::size_t rays = 0, valid_reference = 0, valid_test = 0, both_valid = 0;
  double vignetting_agreement = 1;  ///< fraction of rays that both pass or both block
  ZoneErrors all;
  ZoneErrors zones[3];  ///< field 0-50 %, 50-80 %, 80-100 %
  ZoneErrors inner;     ///< field 0-80 % (the accuracy goal's domain)
};

Accuracy compare_results(const std::vector<TraceResult>& reference, const std::vector<TraceResult>& test,
                         const std::vector<double>& field);

}  // namespace polyopt
