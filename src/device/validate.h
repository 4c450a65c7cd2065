// Validation on an OpenCL device: the generated polynomial kernel against the independent exact
// tracer kernel (kernels/exact_tracer.cl), on the same device and the same standard rays.
#pragma once

#include <string>
#include <vector>

#include "compile/compiler.h"
#include "compile/ray_set.h"
#include "device/opencl_host.h"

namespace polyopt {

struct ValidateOptions {
  CompileOptions compile;
  int rays = 4000;
  bool double_precision = false;  ///< run the polynomial kernel in double instead of float
};

struct ValidationReport {
  std::string lens, device;
  int degree = 5, num_vars = 4;
  bool fitted = false;        ///< a fit (compile --fit), not a Taylor expansion
  double train_rms_um = NAN;  ///< a fit's error on its own training rays (the report's rays are others)
  bool double_precision = false;
  Accuracy accuracy;
  /// The standard set's field points and pupil rays, and those it could not aim (not compared).
  std::size_t field_points = 0, dropped_field_points = 0, pupil_rays = 0, dropped_pupil_rays = 0;
  std::vector<double> dropped_fields;  ///< the field fraction of each dropped field point
  std::size_t total_terms = 0;         ///< terms in the ray map, transmittance and apertures
  double compile_ms = 0;
  DeviceTimings exact_timings, poly_timings;
  /// Largest |float kernel - double kernel| image position over the rays both pass (um): what
  /// single precision costs. NaN when the report is of the double kernel.
  double float_vs_double_max_um = NAN;
};

/// Compiles `lens`, builds the standard rays, runs both kernels on `device`, compares.
ValidationReport validate_lens(const Lens& lens, const ValidateOptions& options, OpenCLContext& device);

/// Which of the generated batch kernels runs (emit/emitter.h): PREFIX_trace_rays (one work item
/// per interleaved ray), PREFIX_trace_rays_lanes (the same layout, PREFIX_LANES rays per work
/// item on vector types) or PREFIX_trace_soa (structure of arrays, PREFIX_LANES per work item).
enum class RayLayout { interleaved, interleaved_lanes, soa };

/// Rays per work item of the lanes kernels as the device code is built here (PREFIX_LANES).
inline constexpr std::size_t kKernelLanes = 16;

/// Runs the generated kernel of `compiled` (`layout`'s) over `rays` on `device`, or with ghost >= 0
/// PREFIX_ghost_trace_rays for that ghost of compiled.ghosts (interleaved only).
std::vector<TraceResult> trace_polynomial_device(OpenCLContext& device, const CompiledLens& compiled,
                                                 const std::vector<RayIn>& rays, bool double_precision,
                                                 DeviceTimings* timings = nullptr,
                                                 RayLayout layout = RayLayout::interleaved, int ghost = -1);

/// One ghost's report: its path and its system checked as validate_lens checks a lens.
struct GhostValidation {
  GhostPath path;
  ValidationReport report;
};

/// Compiles every ghost of `lens` (compile_ghosts) into one lens, as compile --ghosts does, and
/// checks each through PREFIX_ghost_trace_rays of that lens's one program (one build per
/// precision for all ghosts) against the exact kernel following the ghost's path, on the standard
/// rays of the ghost's unfolded lens.
std::vector<GhostValidation> validate_ghosts(const Lens& lens, const ValidateOptions& options, OpenCLContext& device);

}  // namespace polyopt
