// polyopt render on an OpenCL device: the renderer of render/renderer.h as one kernel
// (kernels/render.cl) appended to the emitted OpenCL C of the compiled lens, so the device calls
// the same lens_sample_aperture that every target gets. Same options, scene, random numbers and
// normalisation as the CPU render, which stays the reference (and the only path for --exact).
#pragma once

#include "device/opencl_host.h"
#include "render/renderer.h"

namespace polyopt {

/// The render of render() on `device` (options.exact is refused: the exact aiming is CPU-only).
/// The kernel runs in float unless options.double_precision; it is launched over blocks of
/// pixels, `progress` called after each block with the fraction done. stats->seconds counts
/// everything (the kernel build included), stats->kernel_seconds the kernels alone.
Image render_device(OpenCLContext& device, const Lens& lens, const CompiledLens& compiled, const RenderOptions& options,
                    RenderStats* stats = nullptr, const std::function<void(double)>& progress = {});

/// The OpenCL C of the render kernel for `compiled`: the emitted lens (prefix "lens") and
/// kernels/render.cl, whose kernel is "lens_render".
std::string render_kernel_source(const CompiledLens& compiled, bool double_precision);

}  // namespace polyopt
