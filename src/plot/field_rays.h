// The rays the plots draw: the beam of one field point, aimed at the real stop as the standard
// ray set aims its rays (compile/ray_aiming.h), and the field heights a plot samples.
#pragma once

#include <functional>
#include <memory>

#include "compile/ray_aiming.h"
#include "optics/surface.h"
#include "optics/tracer.h"

namespace polyopt::plot {

/// Whether any surface is a cylinder (the lens has two sections to draw).
bool is_anamorphic(const Lens& lens);

/// The image height of 100 % field along the section `axis` (0 = x, 1 = y): the sensor's
/// half-diagonal for a rotationally symmetric lens (which looks the same in every meridian), the
/// half-width or half-height of the sensor for an anamorphic one.
double full_field_mm(const Lens& lens, int axis);

/// The beam of the object point imaged (by the real chief ray at infinity, paraxially for a
/// finite object, as the standard ray set does) at (hx, hy) on the image plane.
class FieldBeam {
 public:
  /// `lens` as traced, `image_distance_mm` after its last vertex. With `paraxial_field` the
  /// object point is the paraxial one of (hx, hy) also at infinity (slope h / efl), so
  /// the real chief ray lands where distortion puts it.
  FieldBeam(const Lens& lens, double hx, double hy, double lambda_nm, double image_distance_mm,
            bool paraxial_field = false);
  /// False when even the chief ray could not be aimed at the stop centre.
  bool ok() const { return ok_; }
  /// The ray through the stop at (px, py) times the stop radius (the pupil in normalised
  /// coordinates); false when aiming fails.
  bool ray(double px, double py, RayIn& out) const;
  double lambda_nm() const { return lambda_; }

 private:
  std::shared_ptr<const StopTracer> stop_;
  std::function<RayIn(double, double)> make_;
  double chief_u_ = 0, chief_v_ = 0, lambda_ = 550;
  bool ok_ = false;
};

}  // namespace polyopt::plot
