// A whole lens traced with the ray-transfer formulas, for any number type: with double it is the
// exact tracer, with truncated polynomials it builds the lens's polynomial system directly
// (each surface's formula applied to the polynomial ray, which composes the elements on the fly).
#pragma once

#include <cmath>
#include <vector>

#include "optics/coating.h"
#include "optics/ray_transfer.h"

namespace polyopt {

/// Traces `ray` from the plane z = 0 through the first vertex to the image plane, a distance
/// `image_distance` after the last vertex. `index(material)` gives each medium's index as a T;
/// `on_surface(i, hit)` is called at every surface with the intersection point and may block the
/// ray (rims, stop). `lambda_nm`, the wavelength as a T, is what the losses need: on return
/// `transmittance` is the product of each refracting surface's transmittance (Fresnel, or its
/// coating's, optics/coating.h), the reflectance of a ghost's partial reflections
/// (Surface::far_side) and, when lens.absorption is set, of each absorbing glass's
/// internal transmittance exp(-alpha(lambda) l) over the path l from its first surface's hit point
/// to the next (the image plane after the last surface). With lambda_nm null (the paraxial traces)
/// it is the uncoated Fresnel product. Returns the blocking reason and sets `blocked_at` to the
/// surface (or -1). docs/transmittance.md has the formulas.
template <class T, class IndexFn, class SurfaceFn>
BlockReason trace_lens(const Lens& lens, PlaneRay<T>& ray, IndexFn&& index, const T* lambda_nm, double image_distance,
                       SurfaceFn&& on_surface, T& transmittance, int& blocked_at) {
  using std::exp;
  blocked_at = -1;
  bool first_transmittance = true;
  auto attenuate = [&](const T& factor) {
    transmittance = first_transmittance ? factor : transmittance * factor;
    first_transmittance = false;
  };
  // The path in the medium after the previous surface, from its hit point so far.
  T path = ray.x * 0.0;
  // Multiplies in the internal transmittance of the medium after surface i over `path`.
  auto absorb = [&](std::size_t i) {
    const OpticalMaterial& medium = lens.surfaces[i].material;
    if (lambda_nm && lens.absorption && medium.absorbs())
      attenuate(exp(-(medium.absorption_coefficient(*lambda_nm) * path)));
  };
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const Surface& surface = lens.surfaces[i];
    if (i > 0) {
      T step;
      if (auto b = transfer::propagate(ray, lens.surfaces[i - 1].thickness, &step); b != BlockReason::none) {
        blocked_at = static_cast<int>(i);
        return b;
      }
      path = path + step;
    }
    InterfaceHit<T> hit;
    const T n1 = index(lens.medium_before(i));
    const T n2 = index(surface.material);
    auto at_surface = [&](const T& x, const T& y) { return on_surface(i, x, y); };
    if (auto b = transfer::interface(surface, ray, n1, n2, hit, at_surface); b != BlockReason::none) {
      blocked_at = static_cast<int>(i);
      return b;
    }
    if (i > 0) {
      path = path + hit.path_in;
      absorb(i - 1);
    }
    if (!surface.stop && !surface.reflect) {
      if (lambda_nm && !surface.coating.empty())
        hit.transmittance = coated_interface(surface.coating, n1, n2, hit.cos_i, hit.cos_t, *lambda_nm).transmittance;
      attenuate(hit.transmittance);
    }
    if (surface.reflect && surface.far_side && lambda_nm) {
      // A ghost's reflection off an interface: its reflectance against the far side's medium, all
      // of the light beyond the critical angle.
      using std::sqrt;
      const T n_far = index(*surface.far_side);
      const T cos2_t = 1.0 - (n1 / n_far) * (n1 / n_far) * (1.0 - hit.cos_i * hit.cos_i);
      if (constant_part(cos2_t) > 0)
        attenuate(coated_interface(surface.coating, n1, n_far, hit.cos_i, sqrt(cos2_t), *lambda_nm).reflectance);
    }
    path = hit.path_out;
  }
  if (first_transmittance) {
    transmittance = ray.x * 0.0 + 1.0;
    first_transmittance = false;
  }
  T step;
  if (auto b = transfer::propagate(ray, image_distance, &step); b != BlockReason::none) {
    blocked_at = static_cast<int>(lens.surfaces.size());
    return b;
  }
  if (!lens.surfaces.empty()) {
    path = path + step;
    absorb(lens.surfaces.size() - 1);
  }
  return BlockReason::none;
}

/// trace_lens without the wavelength: no absorption, no coatings (for the paraxial traces, which
/// need no transmittance).
template <class T, class IndexFn, class SurfaceFn>
BlockReason trace_lens(const Lens& lens, PlaneRay<T>& ray, IndexFn&& index, double image_distance,
                       SurfaceFn&& on_surface, T& transmittance, int& blocked_at) {
  return trace_lens(lens, ray, index, static_cast<const T*>(nullptr), image_distance, on_surface, transmittance,
                    blocked_at);
}

/// The image distance to use: `requested` unless NaN, else the last surface's thickness.
inline double image_distance_of(const Lens& lens, double requested) {
  if (!std::isnan(requested)) return requested;
  return lens.surfaces.empty() ? 0.0 : lens.surfaces.back().thickness;
}

}  // namespace polyopt
