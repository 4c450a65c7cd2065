// Lens flare: the ghost images of the scene's point lights (issue 16). Each ghost of a compiled
// lens (CompiledLens::ghosts, compile --ghosts) maps a ray entering the lens to where the light
// lands after reflecting at surface j and then at surface i; light-tracing a point light through
// every ghost adds its flare to a render (Hullin, Eisemann, Seidel, Lee, "Physically-based
// real-time lens flare rendering", SIGGRAPH 2011, trace every two-reflection path the same way,
// through the lens; here through each ghost's polynomials, or the exact tracer as the reference).
#pragma once

#include <vector>

#include "compile/compiler.h"
#include "optics/surface.h"
#include "render/image.h"
#include "render/renderer.h"

namespace polyopt {

struct FlareOptions {
  /// The rays of each light, channel and ghost: the corners of a grid x grid square grid over the
  /// entrance disc.
  int grid = 160;
  /// Radius of the disc on the first vertex plane the rays enter through, mm; 0 = the first
  /// surface's clear radius (every ray that can enter the lens).
  double entrance_radius_mm = 0;
};

/// The flux (W, for a light's rgb of 1 W/sr or 1 W/mm^2) each ghost carried to the sensor plane,
/// per light and channel: flux[light][channel][ghost], wherever it lands (in the picture or not).
struct FlareStats {
  std::vector<std::vector<std::vector<double>>> flux;
  double entrance_area_mm2 = 0;     ///< the area of the grid cells inside the entrance disc
  std::size_t rays = 0, cells = 0;  ///< rays traced, cells whose four corners all passed
};

/// Adds to `image` (a render of `plan`) the ghosts of every point light of plan.scene: per light,
/// channel and ghost of compiled.ghosts, the rays from the light through the corners of a square
/// grid over the entrance disc on the first vertex plane, each traced through the ghost's
/// polynomials (or with options.exact through the exact tracer along the ghost's path, the
/// unfolded lens ghost_lens). As in Hullin et al. 2011, each grid cell whose four corners pass is
/// two triangles on the sensor, and each triangle spreads its flux evenly over its area there:
/// half the cell's area times cos(theta) times the mean transmittance of its corners, times the
/// light's irradiance (at infinity) or its intensity over r^2 (at a finite distance r), added as
/// irradiance times plan.norm (the units of add_point_lights) to the pixels whose centres it
/// covers (to the one under its centroid when it covers none), so the picture is free of noise.
/// The stop is stopped down by options.stop_scale in every ghost; rays that a plane or disc of
/// the scene hides are blocked. Needs a forward compile (a ghost is traced object -> image).
void add_ghosts(Image& image, const RenderPlan& plan, const Lens& lens, const CompiledLens& compiled,
                const RenderOptions& options, const FlareOptions& flare = {}, FlareStats* stats = nullptr);

}  // namespace polyopt
