// Aperture sampling in generated code (docs/sampling.md): the derivative
// polynomials of the ray map and the stop position, a damped Newton solver and
// the weight, as generated code for every target (OpenCL C, CUDA, C99),
// spelled through the table of emit/spelling.h like PREFIX_trace.
#pragma once

#include <string>

#include "compile/compiler.h"
#include "emit/spelling.h"

namespace polyopt {

/// The sampling functions for `lens`, to append after `prefix`_trace (which
/// they call for the rim tests and the transmittance). `prefix` is the
/// identifier prefix P, `macro` its upper-case form PU. Defines, when the lens
/// has an aperture stop among its apertures:
///
///   int P_sample_aperture_status(const PU_REAL sensor[2], const PU_REAL
///   stop[2], PU_REAL lambda_nm,
///                                PU_REAL stop_scale, PU_REAL ray[4], PU_REAL*
///                                weight, int* iterations);
///     0 converged (ray, weight set), 1 no convergence, 2 blocked by an
///     aperture, 3 bad input;
///   int P_sample_aperture(const PU_REAL sensor[2], const PU_REAL stop[2],
///   PU_REAL lambda_nm,
///                         PU_REAL ray[4], PU_REAL* weight);      1 valid, 0
///                         not (stop wide open);
///   __kernel void P_sample_rays(__global const PU_REAL* points, __global
///   PU_REAL* out, int n,
///                               PU_REAL stop_scale);
///     points: 5 reals (sensor x, y, stop u, v, lambda_nm), out: 7 (ray x, y,
///     dx, dy, weight, status, iterations).
/// Without a stop it returns a comment saying so.
/// `use_symmetry`: Newton evaluates the rotationally symmetric form when the lens has one
/// (EmitOptions::use_symmetry), the ray's polynomials otherwise; both share their monomials
/// between the values and the derivatives (compile/eval_plan.h, make_sum_plan).
std::string emit_sampling(const CompiledLens& lens, const Spelling& spelling, const std::string& prefix,
                          const std::string& macro, bool use_symmetry = true);
/// The same for OpenCL C.
std::string emit_sampling_opencl(const CompiledLens& lens, const std::string& prefix, const std::string& macro,
                                 bool use_symmetry = true);
/// What the emitted sampler's polynomial evaluations cost (count_operations' terms, as the
/// sampler is emitted): `newton`, one evaluation of the residual's positions and their Jacobian
/// (once after the start and once per Newton trial); `direction`, the direction's Jacobian for
/// the weight, once per converged sample (forward lenses; zero for a reverse one). Zero
/// without a stop.
struct SamplingOperations {
  PlanOperations newton, direction;
};
SamplingOperations count_sampling_operations(const CompiledLens& lens, bool use_symmetry = true);

/// The declarations of the sampling entry points, for the C target's header
/// ("" without a stop).
std::string sampling_declarations(const CompiledLens& lens, const Spelling& spelling, const std::string& prefix,
                                  const std::string& macro);

}  // namespace polyopt
