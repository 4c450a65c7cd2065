// Ghosts (lens flare): the light that reflects twice inside a lens before it reaches the image.
// A two-reflection path reflects off interface j, travels back toward the object, reflects off
// interface i < j and goes on to the image (Hullin, Eisemann, Seidel, Lee, "Physically-based
// real-time lens flare rendering", SIGGRAPH 2011). Unfolded, the path is itself a sequential lens
// with two mirrors, so the exact tracer traces it and the compiler compiles it like any other.
#pragma once

#include <vector>

#include "optics/surface.h"

namespace polyopt {

/// Reflect at surface `first` (j), then at surface `second` (i < j), then on to the image.
struct GhostPath {
  int first = 0;   ///< j, the later surface, where the light first turns back
  int second = 0;  ///< i < j, where it turns toward the image again
};

/// Whether surface `i` of `lens` is an interface that can reflect a ghost: a refracting surface
/// (not the stop, not a mirror) between two different media.
bool is_ghost_interface(const Lens& lens, std::size_t i);

/// Every two-reflection path of `lens`, j ascending, then i ascending: N (N - 1) / 2 of them for
/// N ghost interfaces. Throws Error for a lens with mirrors (the way back would reflect off them
/// again: not a two-reflection path).
std::vector<GhostPath> ghost_paths(const Lens& lens);

/// `lens` unfolded along `path`: surfaces 0 .. j-1; j as a partial mirror (Surface::far_side =
/// its own medium, so the ray carries its reflectance); j-1 .. i+1 traversed back, each with the
/// medium before it and the negated thickness before it; i as a partial mirror against the
/// medium before it; then i+1 .. the last surface again. Coatings are met in reverse on the way
/// back. Throws Error for a path that is not one of ghost_paths(lens).
Lens ghost_lens(const Lens& lens, const GhostPath& path);

}  // namespace polyopt
