// SCENE.json for polyopt render --scene: textured planes, disc and point lights before the lens, read
// into the flat scene of render/scene.h that the CPU and the device renderers share.
//
//   {
//     "planes": [{"distance_mm": 2000, "centre_mm": [0, 0], "size_mm": [900, 600],
//                 "texture": "checker.png", "radiance": [1, 1, 1]}],
//     "lights": [{"distance_mm": 1200, "centre_mm": [-150, 80], "radius_mm": 6,
//                 "radiance": [8, 6, 4]},
//                {"distance_mm": 900, "centre_mm": [100, 0], "intensity": 500}]
//   }
//
// Distances are before the lens's first vertex (mm, > 0), positions on the plane with +x right
// and +y up as the picture shows them. A plane shows its texture (PNG, sRGB, a path relative to
// the scene file; row 0 at the top) times "radiance" (a number or [r, g, b], linear; default
// 1), or "radiance" alone. Lights are discs of constant radiance, or points of an intensity
// (radiance times area, per steradian; light-traced, see add_point_lights). The nearest thing
// a ray hits gives its radiance; nothing, black.
#pragma once

#include <string>

#include "render/scene.h"

namespace polyopt {

/// Parses `text` (named `where` in errors: "where: /planes/0/size_mm: ..."); textures are read
/// relative to `directory`. Unknown keys are reported all at once with "did you mean".
Scene parse_scene_file(const std::string& text, const std::string& where, const std::string& directory);
/// Reads and parses the file at `path`.
Scene load_scene_file(const std::string& path);

/// A scene argument that names a file rather than a built-in scene (it ends in .json).
bool is_scene_file(const std::string& name);

}  // namespace polyopt
