// First-order (paraxial) optics, read off the linear part of the polynomial systems: focus,
// magnification, focal lengths, principal planes, pupils. Each section (x-z and y-z) separately,
// since they differ for anamorphic lenses.
#pragma once

#include <cmath>

#include "optics/surface.h"
#include "poly/trunc_poly_system.h"

namespace polyopt {

/// Coefficient of x_var in the equation (its linear term).
template <class S, int I, int O>
double linear_coefficient(const TruncPolySystem<S, I, O>& s, int equation, int var) {
  if (s[equation].degree() < 1) return 0.0;
  return static_cast<double>(s[equation][1 + var]);
}

/// Distance after the system's output plane where the rays from one input point meet (x
/// section): the rays that differ in input variable 2 (the pupil point, or dx) are focused where
/// x + t dx stops depending on it, t = -(dx_out/dvar2)^-1 (x_out/dvar2).
template <class S, int I, int O>
S find_focus_X(const TruncPolySystem<S, I, O>& s) {
  return static_cast<S>(-linear_coefficient(s, 0, 2) / linear_coefficient(s, 2, 2));
}
template <class S, int I, int O>
S find_focus_Y(const TruncPolySystem<S, I, O>& s) {
  return static_cast<S>(-linear_coefficient(s, 1, 3) / linear_coefficient(s, 3, 3));
}
/// d x_out / d x_in (the lateral magnification once the output plane is the image plane).
template <class S, int I, int O>
S get_magnification_X(const TruncPolySystem<S, I, O>& s) {
  return static_cast<S>(linear_coefficient(s, 0, 0));
}
template <class S, int I, int O>
S get_magnification_Y(const TruncPolySystem<S, I, O>& s) {
  return static_cast<S>(linear_coefficient(s, 1, 1));
}

/// The 2x2 ray-transfer matrix of one section: (x', u') = (A x + B u, C x + D u), from the first
/// vertex plane to the last vertex plane, u the direction cosine.
struct TransferMatrix {
  double A = 1, B = 0, C = 0, D = 1;
};

/// Paraxial data of one section. Distances are in mm along z; a sign follows +z.
struct SectionData {
  TransferMatrix matrix;
  double efl = INFINITY;             ///< effective focal length (-1/C); infinite when afocal
  double bfl = INFINITY;             ///< last vertex to the back focal point (object at infinity)
  double ffl = INFINITY;             ///< first vertex to the front focal point (negative: before it)
  double front_principal = NAN;      ///< first vertex to the front principal plane
  double back_principal = NAN;       ///< last vertex to the back principal plane
  double image_distance = INFINITY;  ///< last vertex to the image of the object (given distance)
  double magnification = 0;          ///< lateral magnification for that object
  double entrance_pupil = NAN;       ///< first vertex to the entrance pupil
  double entrance_pupil_semi_diameter = NAN;
  double f_number = NAN;  ///< efl / entrance pupil diameter
};

struct ParaxialData {
  SectionData x, y;
};

/// The paraxial data of `lens` at `lambda_nm` for its object distance (infinity when
/// lens.object_at_infinity).
ParaxialData paraxial(const Lens& lens, double lambda_nm);

/// The rim that limits the axial beam from the object, as lens-design programs find the aperture
/// stop of a lens without a marked one: the surface with the smallest ratio of its semi-diameter
/// to the height of the paraxial marginal ray there (both sections; object at the lens's
/// distance), at `lambda_nm`. Surfaces marked `stop` are ignored.
std::size_t find_aperture_stop(const Lens& lens, double lambda_nm);

/// The aperture stop of `lens`: the surface marked `stop`, else lens.limiting_rim, else
/// find_aperture_stop at the lens's wavelength.
std::size_t aperture_stop(const Lens& lens);

/// Transfer matrices of the x and y sections of surfaces [0, count), ending at the vertex plane
/// of surface count - 1 (after it refracts).
void transfer_matrices(const Lens& lens, std::size_t count, double lambda_nm, TransferMatrix& x, TransferMatrix& y);

}  // namespace polyopt
