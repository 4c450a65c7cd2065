#include "device/validate.h"

#include <cmath>

#include "device/exact_device.h"
#include "emit/opencl_emitter.h"

namespace polyopt {

std::vector<TraceResult> trace_polynomial_device(OpenCLContext& device, const CompiledLens& compiled,
                                                 const std::vector<RayIn>& rays, bool double_precision,
                                                 DeviceTimings* timings, RayLayout layout, int ghost) {
  if (ghost >= 0 && layout != RayLayout::interleaved)
    throw Error("trace_polynomial_device", "the ghosts have the interleaved one-ray kernel only");
  EmitOptions eo;
  eo.prefix = "lens";
  eo.double_precision = double_precision;
  const std::string source = emit_opencl(compiled, eo);
  static const char* const kKernels[3] = {"lens_trace_rays", "lens_trace_rays_lanes", "lens_trace_soa"};
  Kernel kernel =
      device.kernel(source, "-cl-std=CL1.2", ghost >= 0 ? "lens_ghost_trace_rays" : kKernels[static_cast<int>(layout)]);
  DeviceTimings t;
  t.build_ms = kernel.build_ms();
  const std::size_t n = rays.size();
  std::vector<TraceResult> out(n);
  if (n == 0) return out;
  // Where real k of ray i is in the buffers: interleaved (5 in, 6 out per ray) or in planes of n.
  const bool soa = layout == RayLayout::soa;
  auto in_at = [&](std::size_t i, std::size_t k) { return soa ? k * n + i : 5 * i + k; };
  auto out_at = [&](std::size_t i, std::size_t k) { return soa ? k * n + i : 6 * i + k; };
  // Upload in the kernel's real type, run, read back.
  auto run = [&](auto zero) {
    using Real = decltype(zero);
    std::vector<Real> in(5 * n);
    for (std::size_t i = 0; i < n; ++i) {
      const double v[5] = {rays[i].x, rays[i].y, rays[i].dx, rays[i].dy, rays[i].lambda_nm};
      for (std::size_t k = 0; k < 5; ++k) in[in_at(i, k)] = static_cast<Real>(v[k]);
    }
    DeviceBuffer bin = device.upload(in, &t);
    DeviceBuffer bout = device.create_output_buffer(6 * n * sizeof(Real), &t);
    if (ghost >= 0)
      kernel.set_args(static_cast<cl_int>(ghost), bin, bout, static_cast<cl_int>(n));
    else
      kernel.set_args(bin, bout, static_cast<cl_int>(n));
    // One work item per ray in whole work-groups of 64, so the implementation can vectorise
    // across them; the lanes kernels take kKernelLanes rays per work item, in groups of 8 (the
    // kernels ignore the work items past the last ray).
    const std::size_t per_item = layout == RayLayout::interleaved ? 1 : kKernelLanes;
    const std::size_t group = per_item == 1 ? 64 : 8, items = (n + per_item - 1) / per_item;
    t.kernel_ms += device.run(kernel, (items + group - 1) / group * group, group);
    const std::vector<Real> res = device.read<Real>(bout, 6 * n, &t);
    for (std::size_t i = 0; i < n; ++i) {
      TraceResult& o = out[i];
      if (res[out_at(i, 5)] != Real(0)) {
        o.x = res[out_at(i, 0)];
        o.y = res[out_at(i, 1)];
        o.dx = res[out_at(i, 2)];
        o.dy = res[out_at(i, 3)];
        o.transmittance = res[out_at(i, 4)];
        o.reason = BlockReason::none;
      } else {
        o.reason = BlockReason::rim;  // the generated kernel reports passed or blocked only
      }
    }
  };
  if (double_precision)
    run(double(0));
  else
    run(float(0));
  if (timings) *timings += t;
  return out;
}

namespace {

/// The report of `compiled` (the system of `lens`, or with ghost >= 0 of `owner`'s ghost, whose
/// unfolded lens `lens` is) against the exact kernel.
ValidationReport validate_system(const Lens& lens, const CompiledLens& compiled, const CompiledLens& owner, int ghost,
                                 const ValidateOptions& options, OpenCLContext& device) {
  ValidationReport report;
  report.lens = lens.name;
  report.device = device.info().to_string();
  report.degree = compiled.degree;
  report.num_vars = compiled.num_vars;
  report.fitted = compiled.domain.fitted;
  report.train_rms_um = compiled.fit.train_rms_um;
  report.double_precision = options.double_precision;
  report.compile_ms = 1000 * compiled.compile_seconds;
  report.total_terms = total_terms(compiled);

  const RaySet set = standard_rays(lens, ray_set_options_for(compiled, options.rays));
  report.field_points = set.field_points;
  report.dropped_field_points = set.dropped_field_points;
  report.pupil_rays = set.pupil_rays;
  report.dropped_pupil_rays = set.dropped_pupil_rays;
  report.dropped_fields = set.dropped_fields;
  const ExactReference reference = exact_reference(lens, compiled);
  const auto exact =
      trace_exact_device(device, reference.lens, set.rays, reference.options, false, &report.exact_timings);
  const auto poly = trace_polynomial_device(device, owner, set.rays, options.double_precision, &report.poly_timings,
                                            RayLayout::interleaved, ghost);
  report.accuracy = compare_results(exact, poly, set.field);
  if (!options.double_precision) {
    const auto poly_double =
        trace_polynomial_device(device, owner, set.rays, true, nullptr, RayLayout::interleaved, ghost);
    report.float_vs_double_max_um = 0;
    for (std::size_t i = 0; i < poly.size(); ++i)
      if (poly[i].valid() && poly_double[i].valid())
        report.float_vs_double_max_um =
            std::max(report.float_vs_double_max_um,
                     1000.0 * std::hypot(poly[i].x - poly_double[i].x, poly[i].y - poly_double[i].y));
  }
  return report;
}

}  // namespace

ValidationReport validate_lens(const Lens& lens, const ValidateOptions& options, OpenCLContext& device) {
  const CompiledLens compiled = compile_lens(lens, options.compile);
  return validate_system(lens, compiled, compiled, -1, options, device);
}

std::vector<GhostValidation> validate_ghosts(const Lens& lens, const ValidateOptions& options, OpenCLContext& device) {
  // The main system is not checked here (validate_lens does): a first-order one keeps the
  // program small, since only its ghosts are run.
  CompileOptions main_options = options.compile;
  main_options.degree = 1;
  main_options.fit = false;
  CompiledLens owner = compile_lens(lens, main_options);
  owner.ghosts = compile_ghosts(lens, options.compile);
  std::vector<GhostValidation> out;
  for (std::size_t g = 0; g < owner.ghosts.size(); ++g) {
    const CompiledGhost& ghost = owner.ghosts[g];
    out.push_back({ghost.path, validate_system(ghost_lens(lens, ghost.path), ghost.system, owner, static_cast<int>(g),
                                               options, device)});
  }
  return out;
}

}  // namespace polyopt
