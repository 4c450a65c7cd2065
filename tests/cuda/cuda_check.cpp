// The CUDA target against the exact tracer on a GPU, with the figures `polyopt validate` reports:
// the generated double Gauss header (degree 9, float) runs the standard rays in its batch kernel,
// the C++ exact tracer traces them in double, and compare_results measures the difference. Exits
// 77 (CTest's "skipped") when there is no CUDA device, saying so; 1 when the accuracy is worse
// than the lens's regression limit for the OpenCL kernel at that degree.
#include <fmt/format.h>

#include <algorithm>
#include <vector>

#include "compile/compiler.h"
#include "compile/prescription.h"
#include "compile/ray_set.h"

extern "C" int polyopt_cuda_trace_rays(const float* rays_in, float* rays_out, int n_rays, int repeat, float* kernel_ms,
                                       char* message, int message_size);

int main() {
  using namespace polyopt;
  const Lens lens = load_lens(POLYOPT_SOURCE_DIR "/lenses/double_gauss_50mm.json");
  CompileOptions o;
  o.degree = POLYOPT_CUDA_DEGREE;  // as the header was generated
  const CompiledLens c = compile_lens(lens, o);
  const RaySet set = standard_rays(lens, ray_set_options_for(c, 4000));
  const ExactReference reference = exact_reference(lens, c);
  std::vector<TraceResult> exact;
  for (const RayIn& r : set.rays) exact.push_back(trace_exact(reference.lens, r, reference.options));

  // The standard rays, then tiled to a million for the throughput.
  const std::size_t n = std::max<std::size_t>(1000000, set.rays.size());
  std::vector<float> in(5 * n), out(6 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const RayIn& r = set.rays[i % set.rays.size()];
    const double v[5] = {r.x, r.y, r.dx, r.dy, r.lambda_nm};
    for (int k = 0; k < 5; ++k) in[5 * i + k] = static_cast<float>(v[k]);
  }
  char message[256] = {};
  float kernel_ms = 0;
  const int rc =
      polyopt_cuda_trace_rays(in.data(), out.data(), static_cast<int>(n), 5, &kernel_ms, message, sizeof message);
  if (rc == 1) {
    fmt::print("polyopt_cuda_check: skipped: {}\n", message);
    return 77;
  }
  if (rc != 0) {
    fmt::print("polyopt_cuda_check: {}\n", message);
    return 1;
  }
  std::vector<TraceResult> got(set.rays.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    const float* r = &out[6 * i];
    if (r[5] != 1) {
      got[i].reason = BlockReason::miss;
      continue;
    }
    got[i].x = r[0];
    got[i].y = r[1];
    got[i].dx = r[2];
    got[i].dy = r[3];
    got[i].transmittance = r[4];
  }
  const Accuracy a = compare_results(exact, got, set.field);
  fmt::print("{}: CUDA kernel (float, degree {}) vs the exact tracer (double, CPU) on {}\n", lens.name, c.degree,
             message);
  fmt::print(
      "  {} rays, {} pass both: RMS {:.3g} um, p99 {:.3g} um, max {:.3g} um (0-80 % field: RMS {:.3g} um; "
      "80-100 %: {:.3g} um); vignetting agreement {:.2f} %\n",
      a.rays, a.both_valid, a.all.rms_position_um, a.all.p99_position_um, a.all.max_position_um,
      a.inner.rms_position_um, a.zones[2].rms_position_um, 100 * a.vignetting_agreement);
  fmt::print("  throughput: {:.3g} rays/s ({} rays, best of 5 kernel runs, {:.3f} ms)\n", n / (kernel_ms / 1000.0), n,
             kernel_ms);
  // The OpenCL float kernel's figures at degree 9 (README, Validation): 1.17 um RMS over 0-80 %.
  return a.inner.rms_position_um <= 2.0 && a.vignetting_agreement >= 0.999 ? 0 : 1;
}
