// The exact ray-transfer formulas of every optical element, written once for any number type.
//
// With T = double these are the exact tracer's steps, and the blocking tests (miss, total
// internal reflection, Newton failure) see the ray itself. With T = TruncPoly they expand the
// element about the axis ray: every +, *, / and sqrt is the truncated power-series operation,
// so the Taylor expansion of the whole lens falls out at any degree, with no coefficient table
// written by hand. The tests then see the axis ray (the polynomials' constant terms).
// Formulas and sign conventions: docs/conventions.md.
#pragma once

#include <cmath>
#include <type_traits>

#include "optics/surface.h"
#include "optics/tracer.h"
#include "poly/series.h"

namespace polyopt {

/// A ray on a plane perpendicular to the axis: position, and the x, y direction cosines.
/// dz = dir * sqrt(1 - dx^2 - dy^2), where dir = +1 toward the image and -1 after a mirror.
template <class T>
struct PlaneRay {
  T x, y, dx, dy;
  double dir = 1.0;
};

/// What an interface step reports besides the new ray.
template <class T>
struct InterfaceHit {
  T x, y;           ///< where the ray meets the surface (for the rim test)
  T transmittance;  ///< Fresnel transmittance of this interface (1 for mirrors)
  /// Geometric path lengths (mm) between the vertex plane and the intersection point: along the
  /// incoming ray from its plane point to the hit, and along the outgoing ray from the hit to its
  /// plane point (negative when the hit lies after the plane). With the propagation steps they
  /// sum to the ray's path inside each medium.
  T path_in, path_out;
  /// Cosines of the angles of incidence and refraction with the normal (for a coating and a
  /// ghost's reflectance; cos_t is 1 at mirrors, both are 1 at the stop).
  T cos_i, cos_t;
};

namespace transfer {

inline double sign_of(double v) { return v < 0 ? -1.0 : 1.0; }
template <class T>
double sign_of(const T& v) {
  return constant_part(v) < 0 ? -1.0 : 1.0;
}
template <class T>
bool finite(const T& v) {
  return std::isfinite(constant_part(v));
}

template <class T>
T sqrt_of(const T& v) {
  using std::sqrt;
  return sqrt(v);
}

/// dz of the ray, or blocked (invalid_ray) when dx^2 + dy^2 >= 1.
template <class T>
BlockReason direction_z(const PlaneRay<T>& r, T& dz) {
  const T arg = 1.0 - r.dx * r.dx - r.dy * r.dy;
  if (!(constant_part(arg) > 0)) return BlockReason::invalid_ray;
  dz = r.dir * sqrt_of(arg);
  return BlockReason::none;
}

/// Moves the ray's plane by `distance` along z: x' = x + distance * dx / dz. When `path` is given
/// it receives the geometric length travelled, distance / dz (mm).
template <class T>
BlockReason propagate(PlaneRay<T>& r, double distance, T* path = nullptr) {
  if (path) *path = r.x * 0.0;
  if (distance == 0.0) return BlockReason::none;
  T dz;
  if (auto b = direction_z(r, dz); b != BlockReason::none) return b;
  const T step = distance / dz;
  r.x = r.x + r.dx * step;
  r.y = r.y + r.dy * step;
  if (path) *path = step;
  return BlockReason::none;
}

/// The surface's sag z(s) and dz/ds as functions of s = rho^2.
template <class T>
void sag(const Surface& surface, const T& s, T& z, T& dz_ds, BlockReason& status) {
  const double c = surface.curvature(), k = surface.conic;
  const T root_arg = 1.0 - (1.0 + k) * c * c * s;
  if (!(constant_part(root_arg) > 0)) {
    status = BlockReason::miss;
    z = s * 0.0;
    dz_ds = z;
    return;
  }
  const T root = sqrt_of(root_arg);
  z = c * s / (1.0 + root);
  dz_ds = c / (2.0 * root);
  // Even asphere: A4 s^2 + A6 s^3 + ...
  T s_power = s;  // s^(j-1) for the term A_{2j+2} s^(j+1) derivative
  for (std::size_t j = 0; j < surface.aspheric.size(); ++j) {
    const double a = surface.aspheric[j];
    const double exponent = static_cast<double>(j + 2);
    if (a != 0.0) {
      z = z + a * (s_power * s);
      dz_ds = dz_ds + (a * exponent) * s_power;
    }
    s_power = s_power * s;
  }
}

template <class T>
T rho2(const Surface& surface, const T& x, const T& y) {
  switch (surface.profile) {
    case Profile::cylindrical_x: return x * x;
    case Profile::cylindrical_y: return y * y;
    default: return x * x + y * y;
  }
}

/// Intersects the ray (on the surface's vertex plane) with the surface, refracts or reflects
/// it, and expresses the new ray on the same vertex plane. n1 and n2 are the indices before and
/// after (equal for the stop; ignored for mirrors). `on_hit(x, y)` sees the intersection point
/// before the ray is refracted, so a rim blocks the ray before the glass acts on it.
template <class T, class HitFn>
BlockReason interface(const Surface& surface, PlaneRay<T>& r, const T& n1, const T& n2, InterfaceHit<T>& hit,
                      HitFn&& on_hit) {
  T dz;
  if (auto b = direction_z(r, dz); b != BlockReason::none) return b;
  hit.transmittance = dz * 0.0 + 1.0;
  hit.path_in = dz * 0.0;
  hit.path_out = hit.path_in;
  hit.cos_i = hit.transmittance;
  hit.cos_t = hit.transmittance;
  // The stop is a plane at its vertex, whatever else the surface says.
  const double c = surface.stop ? 0.0 : surface.curvature();
  const double mx = surface.profile == Profile::cylindrical_y ? 0.0 : 1.0;
  const double my = surface.profile == Profile::cylindrical_x ? 0.0 : 1.0;
  const double k = surface.conic;

  // Intersect the quadric c rho^2 + c (1 + k) z^2 - 2 z = 0 (exact for spheres and conics).
  T t = dz * 0.0;
  if (c != 0.0) {
    const T a = c * (mx * r.dx * r.dx + my * r.dy * r.dy + (1.0 + k) * dz * dz);
    const T B = dz - c * (mx * r.x * r.dx + my * r.y * r.dy);
    const T C = c * (mx * r.x * r.x + my * r.y * r.y);
    const T disc = B * B - a * C;
    if (!(constant_part(disc) >= 0)) {
      if (surface.aspheric.empty()) return BlockReason::miss;
    } else {
      t = C / (B + sign_of(B) * sqrt_of(disc));
      if (!finite(t)) return BlockReason::miss;
    }
  }
  T px = r.x + t * r.dx, py = r.y + t * r.dy, pz = t * dz;

  // Even aspheres: Newton's method on g(t) = z(t) - sag(rho^2(t)) from the quadric's root. For
  // polynomials each step doubles the order to which t is right, so a few fixed steps suffice.
  T slope = dz * 0.0;  // dsag/ds at the hit point
  if (!surface.aspheric.empty() && !surface.stop) {
    const bool scalar = std::is_floating_point<T>::value;
    const int max_steps = scalar ? 32 : 5;
    bool converged = !scalar;
    for (int step = 0; step < max_steps; ++step) {
      BlockReason status = BlockReason::none;
      T z, dz_ds;
      sag(surface, rho2(surface, px, py), z, dz_ds, status);
      if (status != BlockReason::none) return scalar ? BlockReason::newton : BlockReason::miss;
      const T g = pz - z;
      const T dg = dz - dz_ds * 2.0 * (mx * px * r.dx + my * py * r.dy);
      const T delta = g / dg;
      if (!finite(delta)) return BlockReason::newton;
      t = t - delta;
      px = r.x + t * r.dx;
      py = r.y + t * r.dy;
      pz = t * dz;
      if (scalar && std::abs(constant_part(delta)) < 1e-12) {
        converged = true;
        break;
      }
    }
    if (!converged) return BlockReason::newton;
    BlockReason status = BlockReason::none;
    T z;
    sag(surface, rho2(surface, px, py), z, slope, status);
    if (status != BlockReason::none) return BlockReason::newton;
  }
  hit.x = px;
  hit.y = py;
  hit.path_in = t;  // the direction (dx, dy, dz) is a unit vector
  if (auto b = on_hit(px, py); b != BlockReason::none) return b;
  if (surface.stop) return BlockReason::none;

  // Unit normal: the normalised gradient of the implicit surface.
  T gx, gy, gz;
  if (surface.aspheric.empty()) {
    gx = c * mx * px;
    gy = c * my * py;
    gz = c * (1.0 + k) * pz - 1.0;
  } else {
    gx = -2.0 * mx * slope * px;
    gy = -2.0 * my * slope * py;
    gz = pz * 0.0 + 1.0;
  }
  const T inv_norm = 1.0 / sqrt_of(gx * gx + gy * gy + gz * gz);
  const T nx = gx * inv_norm, ny = gy * inv_norm, nz = gz * inv_norm;
  const T mu = r.dx * nx + r.dy * ny + dz * nz;

  T ox, oy, oz;
  hit.cos_i = sign_of(mu) * mu;
  if (surface.reflect) {
    ox = r.dx - 2.0 * mu * nx;
    oy = r.dy - 2.0 * mu * ny;
    oz = dz - 2.0 * mu * nz;
  } else {
    const T eta = n1 / n2;
    const T k2 = 1.0 - eta * eta * (1.0 - mu * mu);
    // At the critical angle (k2 = 0) the refracted ray would graze the surface with T = 0: the
    // light is all reflected, and the ray could not be carried back to the vertex plane.
    if (!(constant_part(k2) > 0)) return BlockReason::total_internal_reflection;
    const T cos_t = sqrt_of(k2);
    const T factor = sign_of(mu) * cos_t - eta * mu;
    ox = eta * r.dx + factor * nx;
    oy = eta * r.dy + factor * ny;
    oz = eta * dz + factor * nz;
    // Fresnel, unpolarised: the mean of the s and p power transmittances.
    const T& cos_i = hit.cos_i;
    hit.cos_t = cos_t;
    const T rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    const T rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
    hit.transmittance = 1.0 - 0.5 * (rs * rs + rp * rp);
  }
  // Back on the vertex plane along the new direction.
  const T back = pz / oz;
  hit.path_out = -back;
  r.x = px - back * ox;
  r.y = py - back * oy;
  r.dx = ox;
  r.dy = oy;
  r.dir = sign_of(oz);
  if (!finite(r.x) || !finite(r.y)) return BlockReason::miss;
  return BlockReason::none;
}

}  // namespace transfer
}  // namespace polyopt

namespace polyopt::transfer {
/// interface() without a rim test.
template <class T>
BlockReason interface(const Surface& surface, PlaneRay<T>& r, const T& n1, const T& n2, InterfaceHit<T>& hit) {
  return interface(surface, r, n1, n2, hit, [](const T&, const T&) { return BlockReason::none; });
}
}  // namespace polyopt::transfer
