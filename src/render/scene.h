// The built-in scenes of polyopt render: what radiance arrives along an
// object-side ray.
//  - chart: a resolution and distortion chart (grid, Siemens star, colour
//  patches) on the plane
//    the lens is focused on (or at infinity, as a function of direction);
//  - bokeh: small disc lights in front of the focus and at it, on black.
#pragma once

#include <array>
#include <cmath>
#include <string>

namespace polyopt {

enum class SceneKind { chart, bokeh };

/// `name` is "chart" or "bokeh"; anything else is an Error naming `where` (with
/// "did you mean").
SceneKind parse_scene(const std::string& name, const std::string& where);

struct Scene {
  SceneKind kind = SceneKind::chart;
  double focus_distance_mm = INFINITY;  ///< the focused plane before the first vertex
  double half_field_tan = 0.4;          ///< tan of the half field along x: the chart spans +-1 there
  double efl_mm = 50;
  /// Linear RGB radiance along the ray (x, y, dx, dy) on the first vertex
  /// plane, travelling into the lens (+z): what it sees when followed back
  /// toward the object.
  std::array<double, 3> radiance(double x, double y, double dx, double dy) const;
};

}  // namespace polyopt
