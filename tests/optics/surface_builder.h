// Surfaces for the tests' hand-built lenses: a spherical (or flat, radius 0) surface by its
// radius, thickness, clear radius and the medium after it, and the few changes tests make to one.
#pragma once

#include <utility>
#include <vector>

#include "optics/surface.h"

namespace polyopt::test {

inline Surface surface(double radius, double thickness, double semi_diameter,
                       const OpticalMaterial& material = OpticalMaterial()) {
  Surface s;
  s.radius = radius;
  s.thickness = thickness;
  s.semi_diameter = semi_diameter;
  s.material = material;
  return s;
}

inline Surface with_conic(Surface s, double conic, std::vector<double> aspheric = {}) {
  s.conic = conic;
  s.aspheric = std::move(aspheric);
  return s;
}

inline Surface as_mirror(Surface s) {
  s.reflect = true;
  return s;
}

inline Surface as_stop(Surface s) {
  s.stop = true;
  return s;
}

inline Surface with_profile(Surface s, Profile profile) {
  s.profile = profile;
  return s;
}

}  // namespace polyopt::test
