// The exact sequential ray tracer (double precision, CPU): the reference every polynomial is
// checked against. Each surface step is the templated formula of optics/ray_transfer.h evaluated
// in double, with the blocking tests (miss, TIR, rims, stop, Newton failure) switched on.
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "optics/surface.h"

namespace polyopt {

enum class BlockReason {
  none = 0,
  miss = 1,  ///< the ray does not meet the surface
  total_internal_reflection = 2,
  rim = 3,          ///< outside the surface's semi-diameter, or inside its central obscuration
  stop = 4,         ///< outside the aperture stop, or inside its central obscuration
  newton = 5,       ///< the asphere intersection did not converge
  invalid_ray = 6,  ///< dx^2 + dy^2 >= 1 or a non-finite input
};

const char* to_string(BlockReason reason);

/// A ray on the plane z = 0 through the first vertex, travelling toward +z.
struct RayIn {
  double x = 0, y = 0;    ///< mm
  double dx = 0, dy = 0;  ///< direction cosines
  double lambda_nm = 550;
};

/// The ray on the image plane. Fields other than reason/surface are NaN when blocked.
struct TraceResult {
  double x = NAN, y = NAN, dx = NAN, dy = NAN;
  /// Product of the surfaces' Fresnel (or coated) transmittances and the glasses' internal
  /// transmittances (docs/transmittance.md), times cos at the image with lambert.
  double transmittance = NAN;
  BlockReason reason = BlockReason::none;
  int surface = -1;  ///< index of the blocking surface, -1 when none
  bool valid() const { return reason == BlockReason::none; }
};

struct TraceOptions {
  double image_distance_mm = NAN;  ///< last vertex to image plane; NaN = the last surface's thickness
  bool lambert = false;            ///< multiply the transmittance by the direction cosine at the image
  bool check_rims = true;          ///< test each surface's semi-diameter, obscuration and the stop
  /// When set: where the ray meets each surface, one entry per surface, NaN past where it stopped
  /// (with check_rims false, at every surface it physically reaches).
  std::vector<std::array<double, 2>>* hits = nullptr;
};

TraceResult trace_exact(const Lens& lens, const RayIn& ray, const TraceOptions& options = {});

}  // namespace polyopt
