// The scenes of polyopt render, as one flat description that the CPU renderer and the device
// kernel (kernels/render.cl) both read: a list of planes and disc lights before the lens,
// ordered near to far, the first one a ray hits gives its radiance.
//  - chart: a resolution and distortion chart (grid, Siemens star, colour patches) on the plane
//    the lens is focused on (or at infinity, as a function of direction);
//  - bokeh: small disc lights in front of the focus and at it, on black;
//  - flare: two distant bright point lights on black, one in the field and one just outside it,
//    for the ghosts (render/flare.h).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace polyopt {

enum class SceneKind { chart, bokeh, flare };

/// `name` is "chart", "bokeh" or "flare"; anything else is an Error naming `where` (with "did you mean").
SceneKind parse_scene(const std::string& name, const std::string& where);

/// What a rectangle shows, in its coordinates s in [-1, 1]^2 (+x right, +y up).
enum class Pattern : int { constant = 0, chart = 1, texture = 2 };

/// A plane perpendicular to the axis at `distance_mm` before the first vertex, or at infinity
/// (distance_mm = INFINITY; positions are then the slopes toward the source, -dx/dz and -dy/dz of
/// the ray travelling into the lens: the limit of position / distance).
struct ScenePrimitive {
  /// point: a point light at `centre` (finite distance), `rgb` its intensity (radiance times
  /// area, per steradian); camera rays never hit it, the renderers light-trace it
  /// (render/renderer.h).
  enum class Shape : int { rectangle = 0, disc = 1, point = 2 };
  Shape shape = Shape::rectangle;
  double distance_mm = INFINITY;
  std::array<double, 2> centre{0, 0};  ///< mm on the plane (or slopes)
  /// Rectangle: half width and height (the pattern's s = +-1); disc: half_size[0] is the radius.
  std::array<double, 2> half_size{1, 1};
  bool bounded = true;  ///< false: the pattern continues past s = +-1 (the built-in chart)
  Pattern pattern = Pattern::constant;
  int texture = -1;                    ///< index into Scene::textures for Pattern::texture
  std::array<double, 3> rgb{1, 1, 1};  ///< linear radiance (a factor on the pattern)
};

/// Linear RGB texels, row 0 at the top (s_y = +1).
struct Texture {
  int width = 0, height = 0;
  std::vector<float> rgb;
  std::string source;  ///< the file it came from, for messages
};

struct Scene {
  std::vector<ScenePrimitive> primitives;  ///< near to far: the first hit wins
  std::vector<Texture> textures;
  /// Linear RGB radiance along the ray (x, y, dx, dy) on the first vertex plane, travelling into
  /// the lens (+z): what it sees when followed back toward the object (black when nothing).
  std::array<double, 3> radiance(double x, double y, double dx, double dy) const;
  /// The primitive that ray meets first (points excepted), or null.
  const ScenePrimitive* first_hit(double x, double y, double dx, double dy) const;
};

/// The chart's reflectance at chart coordinates (cx, cy), +-1 = the half field along x.
std::array<double, 3> chart_pattern(double cx, double cy);

/// A built-in scene for a lens focused at `focus_distance_mm` (INFINITY: at infinity) with
/// focal length `efl_mm` and tan of the half field along x `half_field_tan`: the chart spans +-1
/// of that field; the bokeh lights sit at 0.3, 0.6 and 1 times the focus distance (15 and 60
/// focal lengths and infinity for a lens focused at infinity).
Scene builtin_scene(SceneKind kind, double focus_distance_mm, double half_field_tan, double efl_mm);

/// Orders the primitives near to far (stable: equal distances keep their order).
void sort_near_to_far(Scene& scene);

}  // namespace polyopt
