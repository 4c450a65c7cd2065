#include "device/calibration.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include "base/cpu_dispatch.h"
#include "base/error.h"
#include "base/parallel.h"

namespace polyopt {
namespace {

constexpr int kRuns = 5;                                       // best of
constexpr double kTargetMs = 25;                               // each timed run at least this long
constexpr std::size_t kStreamElements = std::size_t(1) << 23;  // per array: 32 or 64 MB

// ---- OpenCL ---------------------------------------------------------------------------------

// Sixteen chains of multiply-adds and eight of divisions per work item, four steps of each in
// every iteration of a loop, on vectors of LANES reals (the device's native vector width). In
// straight-line code the kernel compiler scheduled the chains one after another (each then
// waits on its own latency); within an iteration they interleave. On scalars PoCL 3 packed the
// chains of one work item into one vector before it vectorised across work items, and then did
// not vectorise across them: the chains waited on each other's latency and the "peak" was a
// third of what the generated lanes kernels reach. Written on vectors as wide as the
// hardware's, each chain fills a vector register by itself. The results are written so that
// nothing is optimised away.
constexpr const char* kCalibrationSource = R"CL(
#ifdef CALIBRATE_DOUBLE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#define REAL double
#else
#define REAL float
#endif
typedef REAL real;
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#if LANES > 1
typedef CAT(REAL, LANES) vec;
#define STORE(v, i, p) CAT(vstore, LANES)(v, i, p)
#else
typedef real vec;
#define STORE(v, i, p) (p)[i] = (v)
#endif
#define CHAINS16(M) M(0) M(1) M(2) M(3) M(4) M(5) M(6) M(7) M(8) M(9) M(10) M(11) M(12) M(13) M(14) M(15)
#define CHAINS8(M) M(0) M(1) M(2) M(3) M(4) M(5) M(6) M(7)
#define TIMES4(S) S S S S
#define DECLARE(k) vec x##k = (vec)((real)(i % 7 + k) * (real)0.01);
#define FMA(k) x##k = x##k * a + b;
#define DIVIDE(k) x##k = b / (x##k + a);
#define ADD(k) + x##k

__kernel void fma_chains(__global real* out, real a, real b, int steps) {
  const size_t i = get_global_id(0);
  CHAINS16(DECLARE)
  for (int s = 0; s < steps; ++s) {
    TIMES4(CHAINS16(FMA))
  }
  STORE((vec)0 CHAINS16(ADD), i, out);
}

__kernel void division_chains(__global real* out, real a, real b, int steps) {
  const size_t i = get_global_id(0);
  CHAINS8(DECLARE)
  for (int s = 0; s < steps; ++s) {
    TIMES4(CHAINS8(DIVIDE))
  }
  STORE((vec)0 CHAINS8(ADD), i, out);
}

__kernel void triad(__global real* a, __global const real* b, __global const real* c, real s) {
  const size_t i = get_global_id(0);
  a[i] = b[i] + s * c[i];
}
)CL";
constexpr int kSteps = 16;  // of the kernels' loops
constexpr double kFmaPerItem = 16 * 4 * kSteps, kDivisionsPerItem = 8 * 4 * kSteps;

/// The best rate (operations per second) of `kernel`, `per_item` operations per work item, its
/// work items doubled until a run takes kTargetMs.
template <class Real>
double chain_rate(OpenCLContext& context, Kernel& kernel, double per_item, Real a, Real b, unsigned lanes) {
  constexpr std::size_t kGroup = 64;  // as the polynomial kernel runs
  per_item *= lanes;
  for (std::size_t items = 64 * kGroup;; items *= 2) {
    const DeviceBuffer out = context.create_buffer(items * lanes * sizeof(Real), CL_MEM_WRITE_ONLY);
    kernel.set_args(out, a, b, kSteps);
    double ms = context.run(kernel, items, kGroup);
    if (ms < kTargetMs && items < (std::size_t(1) << 26)) continue;
    for (int r = 1; r < kRuns; ++r) ms = std::min(ms, context.run(kernel, items, kGroup));
    return per_item * static_cast<double>(items) / (ms * 1e-3);
  }
}

template <class Real>
PeakRates opencl_peaks(OpenCLContext& context, const char* real_name, std::string options) {
  // The device's native vector width for the type: 16 floats on AVX-512, 1 on most GPUs.
  cl_uint lanes = 1;
  const cl::Device device = context.queue().getInfo<CL_QUEUE_DEVICE>();
  check_cl(device.getInfo(
               sizeof(Real) == 8 ? CL_DEVICE_NATIVE_VECTOR_WIDTH_DOUBLE : CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT, &lanes),
           "clGetDeviceInfo");
  if (lanes != 2 && lanes != 4 && lanes != 8 && lanes != 16) lanes = 1;
  options += fmt::format(" -DLANES={}", lanes);
  PeakRates peak;
  peak.where = fmt::format("OpenCL {}, {}, vectors of {}", context.info().to_string(), real_name, lanes);
  Kernel fma = context.kernel(kCalibrationSource, options, "fma_chains");
  Kernel division = context.kernel(kCalibrationSource, options, "division_chains");
  Kernel triad = context.kernel(kCalibrationSource, options, "triad");
  // x -> 0.999 x + 0.001 and x -> 1 / (x + 1) stay near 1 and 0.6: no overflow, no subnormals.
  peak.fma_per_second = chain_rate<Real>(context, fma, kFmaPerItem, Real(0.999), Real(0.001), lanes);
  peak.divisions_per_second = chain_rate<Real>(context, division, kDivisionsPerItem, Real(1), Real(1), lanes);

  const std::vector<Real> ones(kStreamElements, Real(1));
  const DeviceBuffer b = context.upload(ones), c = context.upload(ones);
  const DeviceBuffer a = context.create_buffer(kStreamElements * sizeof(Real), CL_MEM_WRITE_ONLY);
  triad.set_args(a, b, c, Real(0.5));
  context.run(triad, kStreamElements, 64);  // first touch of a
  double best_ms = std::numeric_limits<double>::infinity();
  for (int r = 0; r < 2 * kRuns; ++r) best_ms = std::min(best_ms, context.run(triad, kStreamElements, 64));
  peak.bytes_per_second = 3.0 * sizeof(Real) * kStreamElements / (best_ms * 1e-3);
  return peak;
}

// ---- CPU ------------------------------------------------------------------------------------

// The loops are compiled as the CPU evaluator is (base/cpu_dispatch.h), so that the peaks they
// measure are the ones its code can reach.

// 64 bytes of reals, as the CPU evaluator's blocks of eight doubles.
typedef double Doubles __attribute__((vector_size(64)));
typedef float Floats __attribute__((vector_size(64)));

template <class Lanes, class Real>
POLYOPT_ALWAYS_INLINE inline void fma_chains(long steps, Real a, Real b, Real* result) {
  constexpr int kChains = 16;
  Lanes x[kChains];
  for (int k = 0; k < kChains; ++k) x[k] = Lanes{} + Real(0.01) * static_cast<Real>(k);
  for (long s = 0; s < steps; ++s)
    for (int k = 0; k < kChains; ++k) x[k] = x[k] * a + b;
  Lanes sum = Lanes{};
  for (int k = 0; k < kChains; ++k) sum += x[k];
  *result = sum[0];
}

template <class Lanes, class Real>
POLYOPT_ALWAYS_INLINE inline void division_chains(long steps, Real a, Real b, Real* result) {
  constexpr int kChains = 8;
  Lanes x[kChains];
  for (int k = 0; k < kChains; ++k) x[k] = Lanes{} + Real(0.01) * static_cast<Real>(k);
  for (long s = 0; s < steps; ++s)
    for (int k = 0; k < kChains; ++k) x[k] = b / (x[k] + a);
  Lanes sum = Lanes{};
  for (int k = 0; k < kChains; ++k) sum += x[k];
  *result = sum[0];
}

template <class Real>
POLYOPT_ALWAYS_INLINE inline void triad_loop(Real* a, const Real* b, const Real* c, Real s, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
}

// The results go to memory: a function without side effects could be moved across the clock
// reads around its call.
POLYOPT_CPU_CLONES void fma_chains_double(long steps, double a, double b, double* result) {
  fma_chains<Doubles>(steps, a, b, result);
}
POLYOPT_CPU_CLONES void fma_chains_float(long steps, float a, float b, float* result) {
  fma_chains<Floats>(steps, a, b, result);
}
POLYOPT_CPU_CLONES void division_chains_double(long steps, double a, double b, double* result) {
  division_chains<Doubles>(steps, a, b, result);
}
POLYOPT_CPU_CLONES void division_chains_float(long steps, float a, float b, float* result) {
  division_chains<Floats>(steps, a, b, result);
}
POLYOPT_CPU_CLONES void triad_double(double* a, const double* b, const double* c, double s, std::size_t n) {
  triad_loop(a, b, c, s, n);
}
POLYOPT_CPU_CLONES void triad_float(float* a, const float* b, const float* c, float s, std::size_t n) {
  triad_loop(a, b, c, s, n);
}

/// The best rate of `chains(steps)` (`per_step` operations a step) on this thread, its steps
/// doubled until a run takes kTargetMs of CPU time.
template <class Chains>
double cpu_chain_rate(const Chains& chains, double per_step) {
  long steps = 16;
  for (;;) {
    const double t0 = thread_cpu_seconds();
    chains(steps);
    const double s = thread_cpu_seconds() - t0;
    if (s * 1e3 < kTargetMs && steps < (1L << 30)) {
      steps *= 2;
      continue;
    }
    double best = per_step * static_cast<double>(steps) / s;
    for (int r = 1; r < kRuns; ++r) {
      const double t1 = thread_cpu_seconds();
      chains(steps);
      best = std::max(best, per_step * static_cast<double>(steps) / (thread_cpu_seconds() - t1));
    }
    return best;
  }
}

template <class Real>
PeakRates cpu_peaks_one_thread() {
  constexpr bool is_double = sizeof(Real) == sizeof(double);
  constexpr double lanes = 64.0 / sizeof(Real);
  PeakRates peak;
  Real result = 0;  // written by the chains (through memory, so that they stay where called)
  peak.fma_per_second = cpu_chain_rate(
      [&](long steps) {
        if constexpr (is_double)
          fma_chains_double(steps, 0.999, 0.001, &result);
        else
          fma_chains_float(steps, 0.999f, 0.001f, &result);
      },
      16 * lanes);
  peak.divisions_per_second = cpu_chain_rate(
      [&](long steps) {
        if constexpr (is_double)
          division_chains_double(steps, 1.0, 1.0, &result);
        else
          division_chains_float(steps, 1.0f, 1.0f, &result);
      },
      8 * lanes);
  std::vector<Real> a(kStreamElements, Real(0)), b(kStreamElements, Real(1)), c(kStreamElements, Real(1));
  auto triad = [&] {
    if constexpr (is_double)
      triad_double(a.data(), b.data(), c.data(), 0.5, a.size());
    else
      triad_float(a.data(), b.data(), c.data(), 0.5f, a.size());
  };
  triad();
  double best_s = std::numeric_limits<double>::infinity();
  for (int r = 0; r < kRuns; ++r) {
    const double t0 = thread_cpu_seconds();
    triad();
    best_s = std::min(best_s, thread_cpu_seconds() - t0);
  }
  peak.bytes_per_second = 3.0 * sizeof(Real) * kStreamElements / best_s;
  return peak;
}

}  // namespace

PeakRates measure_opencl_peaks(OpenCLContext& context, bool double_precision) {
  if (double_precision && !context.info().fp64)
    throw Error("opencl", "device " + context.info().to_string() + " has no double precision (cl_khr_fp64)");
  if (double_precision) return opencl_peaks<cl_double>(context, "double", "-cl-std=CL1.2 -DCALIBRATE_DOUBLE");
  // The float divisions correctly rounded, as the exact tracer's float kernel builds them.
  return opencl_peaks<cl_float>(context, "float", "-cl-std=CL1.2 -cl-fp32-correctly-rounded-divide-sqrt");
}

PeakRates measure_cpu_peaks(bool double_precision, unsigned threads) {
  if (threads < 1) throw Error("threads", fmt::format("must be at least 1, got {}", threads));
  // Every thread measures its own rates at once, so that they share the memory and the cores.
  std::vector<PeakRates> each(threads);
  std::vector<std::thread> workers;
  for (unsigned t = 0; t < threads; ++t)
    workers.emplace_back(
        [&, t] { each[t] = double_precision ? cpu_peaks_one_thread<double>() : cpu_peaks_one_thread<float>(); });
  for (std::thread& w : workers) w.join();
  PeakRates peak;
  peak.where =
      fmt::format("CPU, {} thread{}, {}", threads, threads == 1 ? "" : "s", double_precision ? "double" : "float");
  for (const PeakRates& p : each) {
    peak.fma_per_second += p.fma_per_second;
    peak.divisions_per_second += p.divisions_per_second;
    peak.bytes_per_second += p.bytes_per_second;
  }
  return peak;
}

double Roofline::bound() const { return std::min({multiply_add, division, memory}); }

const char* Roofline::limit() const {
  const double b = bound();
  return b == multiply_add ? "multiply-add" : b == division ? "division" : "memory";
}

Roofline roofline(const PlanOperations& ops, double bytes_per_ray, const PeakRates& peak) {
  constexpr double kUnbounded = std::numeric_limits<double>::infinity();
  Roofline r;
  const double slots = ops.fma + ops.other;
  r.multiply_add = slots > 0 ? peak.fma_per_second / slots : kUnbounded;
  r.division = ops.sqrt_div > 0 ? peak.divisions_per_second / ops.sqrt_div : kUnbounded;
  r.memory = bytes_per_ray > 0 ? peak.bytes_per_second / bytes_per_ray : kUnbounded;
  return r;
}

}  // namespace polyopt
