// A small physically based renderer through a compiled lens (docs/sampling.md):
// per pixel it draws sensor points over the pixel and stop points uniformly
// over the (stopped-down) stop, finds the ray with sample_aperture (or the
// exact aiming), and adds weight x scene radiance. CPU threads over rows: the reference, and
// the only path for the exact aiming; render/device_renderer.h is the same render in an OpenCL
// kernel through the emitted PREFIX_sample_aperture.
#pragma once

#include <cstdint>
#include <functional>

#include "compile/compiler.h"
#include "optics/surface.h"
#include "render/image.h"
#include "render/scene.h"

namespace polyopt {

struct RenderOptions {
  int width = 360, height = 0;  ///< height 0 = from the sensor's aspect
  int spp = 16;                 ///< samples per pixel
  double stop_scale = 1;        ///< stopping down (stop_scale_for_fstop)
  bool exact = false;           ///< the exact aiming instead of the polynomials
  SceneKind scene = SceneKind::chart;
  const Scene* scene_file = nullptr;  ///< a loaded SCENE.json, instead of `scene`
  std::uint64_t seed = 1;             ///< same seed, same sensor and stop points (poly and exact alike)
  int threads = 0;                    ///< 0 = the hardware's
  bool double_precision = false;      ///< the device kernel in double (the CPU always is)
};

struct RenderStats {
  std::size_t samples = 0,
              valid = 0;  ///< rays sampled (per wavelength) and those with weight > 0
  double seconds = 0;
  double mean_iterations = 0;  ///< Newton steps per converged polynomial sample
  double kernel_seconds = 0;   ///< the device render's kernels alone (0 on the CPU)
};

/// What the CPU and the device renders share: the picture's size, the scene, the wavelengths
/// of the three channels and the normalisation. Checks the options (Error naming the flag).
struct RenderPlan {
  int width = 0, height = 0;
  double sensor_width_mm = 0, sensor_height_mm = 0;
  Scene scene;
  int channels = 1;  ///< wavelengths sampled: 3 (R, G, B) for a spectral system, else 1 for all
  double lambda_nm[3] = {0, 0, 0};
  double norm = 1;  ///< pixel = irradiance * norm, norm = 4 N^2 / pi
};
RenderPlan plan_render(const Lens& lens, const CompiledLens& compiled, const RenderOptions& options);

/// Adds the scene's point lights to `image` (a render of `plan`): a camera ray never hits a
/// point, so each is light-traced on the host: stop points drawn uniformly (the same
/// counter-based generator, its own stream), trace_light from the light through each (the exact
/// one with options.exact) to the sensor, flux weight x intensity / samples / pixel area added to
/// the pixel it lands in, times plan.norm; rays that a nearer plane or disc blocks add nothing.
/// 256 x spp stop points per light and wavelength, on options.threads threads (0: all), splatted
/// in sample order. A reverse compile without --exact is an Error.
void add_point_lights(Image& image, const RenderPlan& plan, const Lens& lens, const CompiledLens& compiled,
                      const RenderOptions& options);

/// Renders `scene` through `compiled` (made from `lens`). A spectral system (5
/// variables) is sampled at 610, 550 and 465 nm for R, G and B (chromatic
/// aberration); a 4-variable one at its lambda0 for all three. Pixel values are
/// the irradiance divided by that of an ideal lens of the same f-number, pi /
/// (4 N^2), so a white chart on axis is about its radiance. The point lights' ghosts
/// (compiled.ghosts, when there are any) are added by render/flare.h. `progress`, when
/// set, is called after each row with the fraction done.
Image render(const Lens& lens, const CompiledLens& compiled, const RenderOptions& options, RenderStats* stats = nullptr,
             const std::function<void(double)>& progress = {});

}  // namespace polyopt
