// A lens as data: the surfaces of a prescription, object side to image side.
// Conventions (docs/conventions.md): +z toward the image, mm, radius > 0 = centre of curvature
// on the image side, each surface's material is the medium after it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "optics/coating.h"
#include "optics/material.h"

namespace polyopt {

/// Which coordinates the surface is curved along.
enum class Profile {
  rotational = 0,     ///< r^2 = x^2 + y^2
  cylindrical_x = 1,  ///< curved along x only: r^2 = x^2 (power in the x-z section)
  cylindrical_y = 2,  ///< curved along y only: r^2 = y^2
};

struct Surface {
  double radius = 0.0;         ///< mm, 0 = flat
  double thickness = 0.0;      ///< mm to the next surface (signed: negative after a mirror)
  double semi_diameter = 0.0;  ///< clear radius, mm (> 0)
  /// Radius of a centred opaque disc on the surface, mm (0 = none, else below semi_diameter):
  /// the secondary mirror of a catadioptric lens, which makes its bokeh a ring.
  double obscuration = 0.0;
  double conic = 0.0;            ///< k
  std::vector<double> aspheric;  ///< A4, A6, A8, ... (mm^-3, mm^-5, ...)
  Profile profile = Profile::rotational;
  bool stop = false;         ///< the aperture stop (a plane with a radius)
  bool reflect = false;      ///< a mirror
  OpticalMaterial material;  ///< the medium after the surface
  Coating coating;           ///< thin films on the surface (none by default: plain Fresnel)
  /// A ghost's reflection (optics/ghost.h): with `reflect` set, the surface is an interface that
  /// reflects part of the light, and the ray carries its reflectance (Fresnel, or the coating's)
  /// against this medium on the far side. Empty for a prescription's mirrors (they reflect all).
  std::optional<OpticalMaterial> far_side;

  double curvature() const { return radius == 0.0 ? 0.0 : 1.0 / radius; }
  /// Whether a ray meeting the surface at (x, y) passes its rim (a point exactly on it passes; NaN fails).
  bool within_rim(double x, double y) const { return x * x + y * y <= semi_diameter * semi_diameter; }
  /// Whether a ray meeting the surface at (x, y) hits its central obscuration (a point exactly on
  /// the disc's edge passes, as on the rim's).
  bool obscured(double x, double y) const { return obscuration > 0 && x * x + y * y < obscuration * obscuration; }
  bool is_aspheric() const { return !aspheric.empty(); }
};

struct Lens {
  std::string name;
  std::string source;
  double focal_length_mm = 0.0;    ///< nominal, informative (0 = not given); the y section
  double focal_length_x_mm = 0.0;  ///< nominal x-section focal length of an anamorphic lens (0 = same)
  double wavelength_nm = 550.0;
  double object_distance_mm = 0.0;  ///< distance from the object to the first vertex; 0 = infinity
  bool object_at_infinity = true;
  double sensor_width_mm = 36.0;
  double sensor_height_mm = 24.0;
  std::vector<Surface> surfaces;
  /// Whether the glasses absorb: the transmittance includes each glass's internal transmittance
  /// exp(-alpha(lambda) l) over the ray's path l in it (OpticalMaterial::absorption_coefficient).
  /// The prescription's "absorption": false turns it off, for the results of before it existed.
  bool absorption = true;
  /// The aperture stop of a lens with no surface marked `stop`: the rim that limits the axial
  /// beam (optics/paraxial.h, find_aperture_stop), found once when the lens is loaded; -1 = not
  /// determined yet (aperture_stop() then finds it).
  int limiting_rim = -1;

  /// The medium before surface `i` (air before the first).
  const OpticalMaterial& medium_before(std::size_t i) const {
    static const OpticalMaterial air;
    return i == 0 ? air : surfaces[i - 1].material;
  }
};

}  // namespace polyopt
