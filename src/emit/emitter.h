// The compiled lens as source code a renderer includes: OpenCL C 1.2 (NAME.cl), CUDA (NAME.cuh)
// or C99 (NAME.h and NAME.c). One generator writes the lens's evaluation plan
// (compile/eval_plan.h) through each target's spelling (emit/spelling.h), so every target has
// the same entry points with the same semantics, and every monomial is computed once.
#pragma once

#include <string>
#include <vector>

#include "compile/compiler.h"
#include "emit/spelling.h"

namespace polyopt {

struct EmitOptions {
  /// Prefix of every generated identifier (lower case, [a-z0-9_], not starting with a digit);
  /// "" = sanitize_identifier(lens.name). A prefix that is not such an identifier is an Error.
  std::string prefix;
  /// double instead of float as the default real type (enables cl_khr_fp64 in OpenCL).
  bool double_precision = false;
  /// For rotationally symmetric lenses, emit the symmetric form (compile/symmetric_form.h): the
  /// same polynomials in about a quarter of the operations.
  bool use_symmetry = true;
  /// The C target: the name under which NAME.c includes its header ("" = PREFIX.h).
  std::string c_header_name;
};

/// `name` as an identifier: lower case, every run of other characters than [a-z0-9] as one '_',
/// no '_' at either end, "lens_" before a leading digit, "lens" when nothing is left.
std::string sanitize_identifier(const std::string& name);

/// One generated file: its extension (".cl", ".cuh", ".h", ".c") and text.
struct EmittedFile {
  std::string extension;
  std::string text;
};

/// The files of `target` for `lens` (deterministic: the same lens gives the same bytes). With
/// the prefix P (upper case PU for macros) every target defines
///
///   int P_trace(const PU_REAL in[5], PU_REAL out[4], PU_REAL* transmittance);
///   P_trace_rays(const PU_REAL* rays_in, PU_REAL* rays_out, int n_rays);
///
/// in = (x, y, dx, dy, lambda_nm), lambda ignored by 4-variable lenses; P_trace returns 1 when the
/// ray passes and 0 when it is blocked (invalid input, an aperture test, a non-finite result, an
/// output direction with dx^2 + dy^2 >= 1), then out[] and *transmittance are NaN. rays_in holds
/// 5 reals per ray, rays_out 6 (x, y, dx, dy, transmittance, valid as 1 or 0). P_trace_rays is an
/// OpenCL __kernel (one work item per ray), a CUDA __global__ kernel (one thread per ray, any
/// grid covering n_rays) or a C function looping over the rays. PU_REAL is float (double with
/// double_precision) unless defined before the file; PU_LITERAL(v) makes the literals of that
/// type. Throws Error when the lens cannot be stored (check_storable) or the prefix is not an
/// identifier.
std::vector<EmittedFile> emit_target(const CompiledLens& lens, Target target, const EmitOptions& options = {});

/// The OpenCL C source (the one file of emit_target(lens, Target::opencl, options)).
std::string emit_opencl(const CompiledLens& lens, const EmitOptions& options = {});

}  // namespace polyopt
