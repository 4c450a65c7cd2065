// The library of optical elements: each a polynomial system mapping a ray (x, y, dx, dy) on the
// element's vertex plane to a ray on the same plane (docs/conventions.md), at any degree 1..15.
// Each is the Taylor expansion, about the axis ray, of the exact formula in optics/ray_transfer.h.
// The supplement's names (refract_spherical_5, propagate_5, two_plane, ...) give float systems
// of degree 5.
#pragma once

#include <vector>

#include "optics/surface.h"
#include "poly/composition.h"

namespace polyopt {

/// x' = x + dist * dx / dz with dz = dir * sqrt(1 - dx^2 - dy^2).
System44d propagate(double dist, int degree, double dir = 1.0);
/// (xw, yw, xp, yp): a point on a plane `dist` before the input plane and one on it -> the ray.
System44d two_plane(double dist, int degree);
System44d refract_spherical(double R, double n1, double n2, int degree);
System44d reflect_spherical(double R, int degree);
/// Curved along x only (power in the x-z section).
System44d refract_cylindrical_x(double R, double n1, double n2, int degree);
System44d refract_cylindrical_y(double R, double n1, double n2, int degree);
System44d reflect_cylindrical_x(double R, int degree);
System44d reflect_cylindrical_y(double R, int degree);
/// Conic k and even-asphere coefficients A4, A6, ... .
System44d refract_aspheric(double R, double k, const std::vector<double>& coefficients, double n1, double n2,
                           int degree);
System44d reflect_aspheric(double R, double k, const std::vector<double>& coefficients, int degree);
/// Any surface of a prescription (its material is ignored: the indices are given).
System44d surface_element(const Surface& surface, double n1, double n2, int degree);

// The supplement's degree-5 float elements.
System44f propagate_5(float dist);
System44f two_plane_5(float dist);
System44f two_plane(float dist);
System44f refract_spherical_5(float R, float n1, float n2);
System44f reflect_spherical_5(float R);
System44f refract_cylindrical_x_5(float R, float n1, float n2);
System44f refract_cylindrical_y_5(float R, float n1, float n2);
System44f reflect_cylindrical_x_5(float R);
System44f reflect_cylindrical_y_5(float R);

}  // namespace polyopt
