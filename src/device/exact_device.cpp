#include "device/exact_device.h"

#include <cmath>
#include <limits>
#include <string>
#include <string_view>

#include "base/error.h"

namespace polyopt {

std::string_view embedded_exact_tracer_kernel();  // generated from kernels/exact_tracer.cl

namespace {

std::string surface_location(const Lens& lens, std::size_t index) {
  const std::string& lens_name = !lens.source.empty() ? lens.source : lens.name;
  return (lens_name.empty() ? std::string() : lens_name + ": ") + "surface " + std::to_string(index);
}

template <class Real>
std::vector<Real> convert(const std::vector<double>& values) {
  return std::vector<Real>(values.begin(), values.end());
}

template <class Real>
std::vector<TraceResult> run_trace(OpenCLContext& context, const std::vector<double>& surfaces,
                                   const std::vector<double>& media, const std::vector<double>& coatings,
                                   const std::vector<double>& far_sides, int n_surfaces, double image_distance,
                                   bool lambert, const std::vector<RayIn>& rays, const std::string& options,
                                   DeviceTimings* timings) {
  DeviceTimings local;
  Kernel kernel = context.kernel(embedded_exact_tracer_kernel(), options, "trace_exact");
  local.build_ms = kernel.build_ms();

  std::vector<Real> rays_in;
  rays_in.reserve(rays.size() * kDeviceRayInReals);
  for (const RayIn& ray : rays)
    for (double value : {ray.x, ray.y, ray.dx, ray.dy, ray.lambda_nm}) rays_in.push_back(static_cast<Real>(value));

  const DeviceBuffer surface_buffer = context.upload(convert<Real>(surfaces), &local);
  const DeviceBuffer media_buffer = context.upload(convert<Real>(media), &local);
  const DeviceBuffer coating_buffer = context.upload(convert<Real>(coatings), &local);
  const DeviceBuffer far_side_buffer = context.upload(convert<Real>(far_sides), &local);
  const DeviceBuffer in_buffer = context.upload(rays_in, &local);
  const DeviceBuffer out_buffer =
      context.create_output_buffer(rays.size() * kDeviceRayOutReals * sizeof(Real), &local);
  const cl_int n_rays = static_cast<cl_int>(rays.size());
  kernel.set_args(surface_buffer, media_buffer, coating_buffer, far_side_buffer, static_cast<cl_int>(n_surfaces),
                  static_cast<Real>(image_distance), static_cast<cl_int>(lambert ? 1 : 0), in_buffer, out_buffer,
                  n_rays);
  local.kernel_ms = context.run(kernel, rays.size());
  const auto out = context.read<Real>(out_buffer, rays.size() * kDeviceRayOutReals, &local);
  if (timings) *timings += local;

  std::vector<TraceResult> results(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Real* o = out.data() + i * kDeviceRayOutReals;
    TraceResult& r = results[i];
    r.x = o[0];
    r.y = o[1];
    r.dx = o[2];
    r.dy = o[3];
    r.transmittance = o[4];
    r.reason = static_cast<BlockReason>(static_cast<int>(o[6]));
    r.surface = static_cast<int>(o[7]);
  }
  return results;
}

}  // namespace

std::vector<double> pack_surfaces(const Lens& lens) {
  std::vector<double> packed;
  packed.reserve(lens.surfaces.size() * kDeviceSurfaceReals);
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const Surface& s = lens.surfaces[i];
    const auto& coefficients = s.material.coefficients();
    if (s.aspheric.size() > static_cast<std::size_t>(kDeviceMaxAspheric))
      throw Error(surface_location(lens, i), std::to_string(s.aspheric.size()) +
                                                 " aspheric coefficients; the device tracer takes at most " +
                                                 std::to_string(kDeviceMaxAspheric) + " (A4 to A18)");
    if (coefficients.size() > static_cast<std::size_t>(kDeviceMaxCoefficients))
      throw Error(surface_location(lens, i),
                  "material " + s.material.name() + " has " + std::to_string(coefficients.size()) +
                      " coefficients; the device tracer takes at most " + std::to_string(kDeviceMaxCoefficients));
    double record[kDeviceSurfaceReals] = {};
    record[0] = s.curvature();
    record[1] = s.conic;
    record[2] = s.thickness;
    record[3] = s.semi_diameter;
    record[4] = static_cast<double>(static_cast<int>(s.profile));
    record[5] = s.reflect ? 1.0 : 0.0;
    record[6] = s.stop ? 1.0 : 0.0;
    record[7] = static_cast<double>(s.aspheric.size());
    for (std::size_t j = 0; j < s.aspheric.size(); ++j) record[8 + j] = s.aspheric[j];
    record[16] = static_cast<double>(static_cast<int>(s.material.formula()));
    record[17] = static_cast<double>(coefficients.size());
    for (std::size_t j = 0; j < coefficients.size(); ++j) record[18 + j] = coefficients[j];
    record[40] = s.obscuration;
    packed.insert(packed.end(), record, record + kDeviceSurfaceReals);
  }
  return packed;
}

std::vector<double> pack_media(const Lens& lens) {
  std::vector<double> packed(lens.surfaces.size() * kDeviceMediumReals, 0.0);
  if (!lens.absorption) return packed;
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const auto& table = lens.surfaces[i].material.extinction();
    if (table.size() > static_cast<std::size_t>(kDeviceMaxExtinction))
      throw Error(surface_location(lens, i),
                  "material " + lens.surfaces[i].material.name() + " has " + std::to_string(table.size()) +
                      " extinction entries; the device tracer takes at most " + std::to_string(kDeviceMaxExtinction));
    double* record = packed.data() + i * kDeviceMediumReals;
    record[0] = static_cast<double>(table.size());
    for (std::size_t j = 0; j < table.size(); ++j) {
      record[1 + 2 * j] = table[j].first;
      record[2 + 2 * j] = table[j].second;
    }
  }
  return packed;
}

std::vector<double> pack_coatings(const Lens& lens) {
  std::vector<double> packed(lens.surfaces.size() * kDeviceCoatingReals, 0.0);
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const auto& layers = lens.surfaces[i].coating.layers;
    if (layers.size() > static_cast<std::size_t>(kDeviceMaxLayers))
      throw Error(surface_location(lens, i), "a coating of " + std::to_string(layers.size()) +
                                                 " layers; the device tracer takes at most " +
                                                 std::to_string(kDeviceMaxLayers));
    double* record = packed.data() + i * kDeviceCoatingReals;
    record[0] = static_cast<double>(layers.size());
    for (std::size_t j = 0; j < layers.size(); ++j) {
      record[1 + 2 * j] = layers[j].index;
      record[2 + 2 * j] = layers[j].thickness_nm;
    }
  }
  return packed;
}

std::vector<double> pack_far_sides(const Lens& lens) {
  std::vector<double> packed(lens.surfaces.size() * kDeviceFarSideReals, 0.0);
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const auto& far = lens.surfaces[i].far_side;
    if (!far) continue;
    const auto& coefficients = far->coefficients();
    if (coefficients.size() > static_cast<std::size_t>(kDeviceMaxCoefficients))
      throw Error(surface_location(lens, i), "material " + far->name() + " has " + std::to_string(coefficients.size()) +
                                                 " coefficients; the device tracer takes at most " +
                                                 std::to_string(kDeviceMaxCoefficients));
    double* record = packed.data() + i * kDeviceFarSideReals;
    record[0] = 1.0;
    record[1] = static_cast<double>(static_cast<int>(far->formula()));
    record[2] = static_cast<double>(coefficients.size());
    for (std::size_t j = 0; j < coefficients.size(); ++j) record[3 + j] = coefficients[j];
  }
  return packed;
}

std::vector<TraceResult> trace_exact_device(OpenCLContext& context, const Lens& lens, const std::vector<RayIn>& rays,
                                            const TraceOptions& options, bool use_float, DeviceTimings* timings) {
  if (rays.empty()) return {};
  if (!use_float && !context.info().fp64)
    throw Error("opencl", "device " + context.info().to_string() +
                              " has no double precision (cl_khr_fp64); the exact tracer needs it "
                              "(or use its float variant)");
  std::vector<double> surfaces = pack_surfaces(lens);
  if (!options.check_rims)
    for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
      surfaces[i * kDeviceSurfaceReals + 3] = std::numeric_limits<double>::infinity();
      surfaces[i * kDeviceSurfaceReals + 40] = 0.0;  // no obscuration either
    }
  double image_distance = options.image_distance_mm;
  if (std::isnan(image_distance)) image_distance = lens.surfaces.empty() ? 0.0 : lens.surfaces.back().thickness;

  const std::vector<double> media = pack_media(lens);
  const std::vector<double> coatings = pack_coatings(lens);
  const std::vector<double> far_sides = pack_far_sides(lens);
  const int n_surfaces = static_cast<int>(lens.surfaces.size());
  if (use_float)
    return run_trace<cl_float>(context, surfaces, media, coatings, far_sides, n_surfaces, image_distance,
                               options.lambert, rays,
                               "-cl-std=CL1.2 -DREAL=float -cl-fp32-correctly-rounded-divide-sqrt", timings);
  return run_trace<cl_double>(context, surfaces, media, coatings, far_sides, n_surfaces, image_distance,
                              options.lambert, rays, "-cl-std=CL1.2", timings);
}

namespace {

/// The refractive index at the ray's wavelength (refractive_index in the kernel).
PlanOperations index_operations(const OpticalMaterial& material) {
  const std::size_t n = material.coefficients().size();
  const double pairs = static_cast<double>(n > 1 ? (n - 1) / 2 : 0);
  PlanOperations ops;
  ops.other = 1;  // L = lambda / 1000
  switch (material.formula()) {
    case DispersionFormula::constant: break;
    case DispersionFormula::sellmeier:  // L^2, 1 + c0; per pair c L^2 / (L^2 - c'), added; sqrt
      ops.other += 2 + 3 * pairs;
      ops.sqrt_div += pairs + 1;
      break;
    case DispersionFormula::power_series:  // per pair c L^e (about two multiplies), added; sqrt
      ops.other += 2 * pairs;
      ops.fma += pairs;
      ops.sqrt_div += 1;
      break;
    default:  // Cauchy, Herzberger, Conrady, two resonances: a few terms and quotients
      ops.other += 6;
      ops.fma += 4;
      ops.sqrt_div += 2;
      break;
  }
  return ops;
}

PlanOperations surface_operations(const Surface& s) {
  PlanOperations ops = index_operations(s.material);
  const double n_aspheric = static_cast<double>(s.aspheric.size());
  // The intersection point p = (x, y, 0) + t d, the rim test |p|^2 <= r^2, and the step to the
  // next vertex plane, (next - pz) / dz: also at the stop, where t = 0.
  ops.fma += 2 + 1 + 2;
  ops.other += 1 + 2 + 1;
  ops.sqrt_div += 1;
  if (s.stop) return ops;
  // The quadric's root: a, B, C, the discriminant, sqrt, C / (B +- sqrt).
  ops.fma += 6;
  ops.other += 14;
  ops.sqrt_div += 2;
  if (n_aspheric > 0) {
    // Newton steps on z(t) - sag(rho^2(t)) (sag by Horner's rule with its derivative), and the
    // sag's slope once more for the normal.
    ops.fma += kExactNewtonSteps * (9 + 2 * n_aspheric) + 4 + 2 * n_aspheric;
    ops.other += kExactNewtonSteps * (15 + n_aspheric) + 10 + n_aspheric;
    ops.sqrt_div += kExactNewtonSteps * 4 + 3;
  }
  // The unit normal (a sqrt and three divisions) and mu = d . N.
  ops.fma += 3 + 2;
  ops.other += 5 + 1;
  ops.sqrt_div += 4;
  if (s.reflect) {
    ops.fma += 3;
    ops.other += 4;
  } else {
    // Snell's law (eta, cos_t), the Fresnel rs, rp and transmittance, the new direction.
    ops.fma += 12;
    ops.other += 10;
    ops.sqrt_div += 4;
  }
  return ops;
}

}  // namespace

PlanOperations estimate_exact_operations(const Lens& lens) {
  // The input check and dz = sqrt(1 - dx^2 - dy^2).
  PlanOperations ops;
  ops.fma = 1;
  ops.other = 3;
  ops.sqrt_div = 1;
  for (const Surface& s : lens.surfaces) ops += surface_operations(s);
  return ops;
}

}  // namespace polyopt
