// The exact sequential ray tracer on an OpenCL device (kernels/exact_tracer.cl): an
// implementation independent of the C++ tracer, checked ray for ray against it.
// The buffer layouts are documented in docs/device-layout.md.
#pragma once

#include <vector>

#include "compile/eval_plan.h"
#include "device/opencl_host.h"
#include "optics/tracer.h"

namespace polyopt {

/// Reals per record of the kernel's buffers (docs/device-layout.md).
constexpr int kDeviceSurfaceReals = 41;
constexpr int kDeviceRayInReals = 5;
constexpr int kDeviceRayOutReals = 8;
constexpr int kDeviceMaxAspheric = 8;       ///< A4 ... A18
constexpr int kDeviceMaxCoefficients = 22;  ///< material coefficients per surface

constexpr int kDeviceMaxExtinction = 64;  ///< entries of a medium's extinction table
constexpr int kDeviceMediumReals = 1 + 2 * kDeviceMaxExtinction;

/// The absorption of the medium after each surface as kDeviceMediumReals doubles: the number of
/// extinction-table entries (0 for a transparent medium, and for every medium when
/// lens.absorption is off), then (lambda in um, k) pairs. Throws Error for a table of more than
/// 64 entries.
std::vector<double> pack_media(const Lens& lens);

constexpr int kDeviceMaxLayers = 16;  ///< thin-film layers per coating
constexpr int kDeviceCoatingReals = 1 + 2 * kDeviceMaxLayers;

/// Each surface's coating as kDeviceCoatingReals doubles: the number of layers (0 = uncoated),
/// then (index, thickness in nm) pairs in the order the light meets them. Throws Error for a
/// coating of more than 16 layers.
std::vector<double> pack_coatings(const Lens& lens);

constexpr int kDeviceFarSideReals = 3 + kDeviceMaxCoefficients;

/// For each surface, the medium on the far side of a ghost's partial reflection
/// (Surface::far_side) as kDeviceFarSideReals doubles: 1 and the material's formula, coefficient
/// count and coefficients as in the surface record; all 0 for every other surface.
std::vector<double> pack_far_sides(const Lens& lens);

/// The lens as 41 doubles per surface. Throws Error when a surface has more than 8 aspheric
/// terms or its material more than 22 coefficients.
std::vector<double> pack_surfaces(const Lens& lens);

/// An estimate of the operations one ray that passes costs in the kernel trace_exact, counted by
/// hand from kernels/exact_tracer.cl per surface: its refractive index (by its dispersion
/// formula; every surface computes one), the intersection (a quadric's root; with aspheric
/// terms kExactNewtonSteps Newton steps besides), the rim test, and at a refracting surface the
/// normal, Snell's law and the Fresnel transmittance, then the step to the next vertex plane.
/// Blocked rays stop early, so cost less.
constexpr int kExactNewtonSteps = 3;
PlanOperations estimate_exact_operations(const Lens& lens);

/// Traces `rays` through `lens` on the device with the kernel `trace_exact`, in double (the
/// device must have fp64, otherwise Error) or, with `use_float`, in float. The image plane is at
/// options.image_distance_mm from the last vertex (NaN = the last surface's thickness);
/// options.check_rims = false switches off the rims and the stop. Adds the phase times to
/// `timings` when given.
std::vector<TraceResult> trace_exact_device(OpenCLContext& context, const Lens& lens, const std::vector<RayIn>& rays,
                                            const TraceOptions& options, bool use_float = false,
                                            DeviceTimings* timings = nullptr);

}  // namespace polyopt
