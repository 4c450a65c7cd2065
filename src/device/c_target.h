// The C target run on this machine: the generated NAME.h and NAME.c (emit/emitter.h) compiled
// by the system C compiler into a shared object and loaded with dlopen, so that tests can
// check the C target against the CPU evaluator and `polyopt bench --target c` can time it.
#pragma once

#include <string>
#include <vector>

#include "compile/compiler.h"

namespace polyopt {

struct CTargetOptions {
  /// The C compiler: "" = $CC, or cc when CC is not set.
  std::string compiler;
  /// Flags besides -std=c99 -shared -fPIC (the defaults are a renderer's release build for
  /// this machine).
  std::string flags = "-O3 -march=native";
  /// The real type of the generated code: double instead of float.
  bool double_precision = false;
};

class CTargetLibrary {
 public:
  /// Emits the C target of `lens`, compiles and loads it. Throws Error with the compiler's
  /// command and output when it does not compile, or when the shared object cannot be loaded.
  explicit CTargetLibrary(const CompiledLens& lens, const CTargetOptions& options = {});
  ~CTargetLibrary();
  CTargetLibrary(const CTargetLibrary&) = delete;
  CTargetLibrary& operator=(const CTargetLibrary&) = delete;

  bool double_precision() const { return double_precision_; }
  /// The generated PREFIX_trace_rays on buffers of the library's real type (float or double):
  /// 5 reals per ray in, 6 out.
  void trace_rays_raw(const void* rays_in, void* rays_out, int n_rays) const;
  /// The rays through PREFIX_trace_rays, converted to and from the real type; a blocked ray has
  /// reason BlockReason::miss (the generated code says only whether a ray passes).
  std::vector<TraceResult> trace(const std::vector<RayIn>& rays) const;
  /// Whether the lens has PREFIX_sample_rays (it has when it has an aperture stop).
  bool has_sampling() const { return sample_rays_ != nullptr; }
  /// The generated PREFIX_sample_rays on buffers of the library's real type: 5 reals per point
  /// in (sensor x, y, stop u, v, lambda_nm), 7 out (ray x, y, dx, dy, weight, status,
  /// iterations); stop_scale in (0, 1].
  void sample_rays_raw(const void* points, void* out, int n_points, double stop_scale) const;

 private:
  void* handle_ = nullptr;
  void (*trace_rays_)(const void*, void*, int) = nullptr;
  void* sample_rays_ = nullptr;  // void (*)(const REAL*, REAL*, int, REAL), REAL float or double
  bool double_precision_ = false;
};

}  // namespace polyopt
