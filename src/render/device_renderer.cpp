#include "render/device_renderer.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string_view>
#include <vector>

#include "base/error.h"
#include "device/validate.h"
#include "emit/emitter.h"
#include "render/flare.h"

namespace polyopt {

std::string_view embedded_render_kernel();  // generated from kernels/render.cl

namespace {

constexpr int kPrimitiveReals = 16;  // RENDER_REALS of kernels/render.cl

/// The scene as the kernel reads it: 16 reals per primitive (the layout of render.cl) and the
/// textures' texels one after another.
template <class Real>
void pack_scene(const Scene& scene, std::vector<Real>& primitives, std::vector<Real>& texels) {
  std::vector<std::size_t> first_texel;
  for (const Texture& t : scene.textures) {
    first_texel.push_back(texels.size() / 3);
    for (float v : t.rgb) texels.push_back(static_cast<Real>(v));
  }
  // Texel indices travel as reals: in float they must stay exact integers.
  if (sizeof(Real) == 4 && texels.size() / 3 > (std::size_t{1} << 24))
    throw Error("render", fmt::format("the scene's textures have {} texels; the float kernel takes at most 2^24 "
                                      "(use --double)",
                                      texels.size() / 3));
  if (texels.empty()) texels.push_back(0);  // a buffer is never empty
  for (const ScenePrimitive& p : scene.primitives) {
    if (p.shape == ScenePrimitive::Shape::point) continue;  // light-traced on the host
    Real r[kPrimitiveReals] = {};
    r[0] = p.shape == ScenePrimitive::Shape::disc ? 1 : 0;
    const bool far = !std::isfinite(p.distance_mm);
    r[1] = far ? 1 : 0;
    r[2] = static_cast<Real>(far ? 0 : p.distance_mm);
    r[3] = static_cast<Real>(p.centre[0]);
    r[4] = static_cast<Real>(p.centre[1]);
    r[5] = static_cast<Real>(p.half_size[0]);
    r[6] = static_cast<Real>(p.half_size[1]);
    r[7] = p.bounded ? 1 : 0;
    r[8] = static_cast<Real>(static_cast<int>(p.pattern));
    if (p.pattern == Pattern::texture) {
      const Texture& t = scene.textures.at(static_cast<std::size_t>(p.texture));
      r[9] = static_cast<Real>(first_texel[static_cast<std::size_t>(p.texture)]);
      r[10] = static_cast<Real>(t.width);
      r[11] = static_cast<Real>(t.height);
    }
    for (int c = 0; c < 3; ++c) r[12 + c] = static_cast<Real>(p.rgb[c]);
    primitives.insert(primitives.end(), r, r + kPrimitiveReals);
  }
  if (primitives.empty()) primitives.resize(kPrimitiveReals);  // n_primitives = 0 reads none
}

}  // namespace

std::string render_kernel_source(const CompiledLens& compiled, bool double_precision) {
  EmitOptions eo;
  eo.prefix = "lens";
  eo.double_precision = double_precision;
  return emit_opencl(compiled, eo) + "\n" + std::string(embedded_render_kernel());
}

Image render_device(OpenCLContext& device, const Lens& lens, const CompiledLens& compiled, const RenderOptions& o,
                    RenderStats* stats, const std::function<void(double)>& progress) {
  if (o.exact) throw Error("--exact", "the exact aiming runs on the CPU only (leave out --device)");
  const RenderPlan plan = plan_render(lens, compiled, o);
  bool has_stop = false;
  for (const Aperture& a : compiled.apertures) has_stop = has_stop || a.stop;
  if (!has_stop)
    throw Error(compiled.name,
                "aperture sampling needs the aperture stop (a surface with \"stop\": true) among the compiled "
                "apertures; the lens has none (or it was pruned)");
  if (o.double_precision && !device.info().fp64)
    throw Error("--double", "the device " + device.info().to_string() + " has no double precision");
  const auto start = std::chrono::steady_clock::now();
  // A forward lens renders kKernelLanes (LENS_LANES) pixels per work item through the sampler's lanes form;
  // a reverse one, whose sampler has no lanes form, one pixel per work item.
  const bool lanes = !compiled.reverse;
  Kernel kernel = device.kernel(render_kernel_source(compiled, o.double_precision), "-cl-std=CL1.2",
                                lanes ? "lens_render_lanes" : "lens_render");

  Image image;
  image.width = plan.width;
  image.height = plan.height;
  const std::size_t n_pixels = static_cast<std::size_t>(plan.width) * plan.height;
  image.rgb.assign(3 * n_pixels, 0.f);
  std::size_t valid = 0, iterations = 0;
  double kernel_ms = 0;

  auto run = [&](auto zero) {
    using Real = decltype(zero);
    std::vector<Real> primitives, texels;
    pack_scene(plan.scene, primitives, texels);
    std::size_t n_packed = 0;
    for (const ScenePrimitive& p : plan.scene.primitives) n_packed += p.shape != ScenePrimitive::Shape::point;
    DeviceBuffer primitive_buffer = device.upload(primitives), texel_buffer = device.upload(texels);
    // Blocks of about 2^18 samples: each launch stays far from the device timeout, and the
    // progress line moves.
    const std::size_t per_pixel = static_cast<std::size_t>(o.spp) * plan.channels;
    const std::size_t group = 64;
    const std::size_t block =
        std::min(n_pixels, std::max<std::size_t>(group, ((1u << 18) / per_pixel + group - 1) / group * group));
    DeviceBuffer rgb = device.create_buffer(3 * block * sizeof(Real), CL_MEM_WRITE_ONLY);
    DeviceBuffer counts = device.create_buffer(2 * block * sizeof(cl_int), CL_MEM_WRITE_ONLY);
    for (std::size_t first = 0; first < n_pixels; first += block) {
      const std::size_t n = std::min(block, n_pixels - first);
      const auto common = [&](auto&&... rest) {
        kernel.set_args(primitive_buffer, static_cast<cl_int>(n_packed), texel_buffer, rgb, counts,
                        static_cast<cl_int>(first), static_cast<cl_int>(n), static_cast<cl_int>(plan.width),
                        static_cast<cl_int>(plan.height), static_cast<cl_int>(o.spp),
                        static_cast<Real>(plan.sensor_width_mm), static_cast<Real>(plan.sensor_height_mm),
                        static_cast<Real>(o.stop_scale), static_cast<cl_ulong>(o.seed),
                        static_cast<cl_int>(plan.channels), static_cast<Real>(plan.lambda_nm[0]),
                        static_cast<Real>(plan.lambda_nm[1]), static_cast<Real>(plan.lambda_nm[2]), rest...);
      };
      if (lanes) {
        common();
        // In work-groups of 8, as the trace's lanes kernels run (device/validate.cpp).
        const std::size_t items = (n + kKernelLanes - 1) / kKernelLanes;
        kernel_ms += device.run(kernel, (items + 7) / 8 * 8, 8);
      } else {
        common(static_cast<cl_int>(1));
        kernel_ms += device.run(kernel, (n + group - 1) / group * group, group);
      }
      const std::vector<Real> sums = device.read<Real>(rgb, 3 * n);
      const std::vector<cl_int> c = device.read<cl_int>(counts, 2 * n);
      for (std::size_t i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k)
          image.rgb[3 * (first + i) + k] = static_cast<float>(static_cast<double>(sums[3 * i + k]) / o.spp * plan.norm);
        valid += static_cast<std::size_t>(c[2 * i]);
        iterations += static_cast<std::size_t>(c[2 * i + 1]);
      }
      if (progress) progress(static_cast<double>(first + n) / n_pixels);
    }
  };
  if (o.double_precision)
    run(double(0));
  else
    run(float(0));
  add_point_lights(image, plan, lens, compiled, o);
  add_ghosts(image, plan, lens, compiled, o);
  if (stats) {
    stats->samples = n_pixels * o.spp * plan.channels;
    stats->valid = valid;
    stats->mean_iterations = valid ? static_cast<double>(iterations) / valid : 0;
    stats->kernel_seconds = kernel_ms / 1000;
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return image;
}

}  // namespace polyopt
