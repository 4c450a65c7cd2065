// What the machine can do, measured: the peak multiply-add rate, division rate and memory
// bandwidth of an OpenCL device or of this CPU, by small calibration kernels run on it (never
// datasheet numbers), and the roofline bound they put on a kernel of known cost.
//
// The calibration kernels:
// - multiply-adds: 16 independent chains x = x * a + b per work item (contracted to fused
//   multiply-adds where the device has them, as the generated kernels are) or per
//   lane block (the CPU), so that the pipelines stay full whatever their latency;
// - divisions: 8 independent chains x = b / (x + a), counted as one division each step;
// - bandwidth: the streaming triad a[i] = b[i] + s c[i] over arrays far larger than the caches,
//   counted as 3 reals moved per element (the write's read-for-ownership is not counted, as
//   STREAM does not, and as the kernels' own bytes per ray do not).
// The CPU loops are compiled like the CPU evaluator (compile/evaluator.cpp): vector types of
// eight doubles or sixteen floats, cloned for AVX2 and AVX-512 and chosen at load time, so they
// measure what that code can reach. Each rate is the best of several runs: on a loaded machine
// the best is the closest to what the hardware does.
#pragma once

#include <string>

#include "compile/eval_plan.h"
#include "device/opencl_host.h"

namespace polyopt {

struct PeakRates {
  std::string where;                ///< "OpenCL 0:0 pthread-..., float", "CPU, 1 thread, double"
  double fma_per_second = 0;        ///< multiply-adds per second
  double divisions_per_second = 0;  ///< divisions per second
  double bytes_per_second = 0;      ///< streaming memory bandwidth
};

/// The peaks of the device of `context` in float, or in double (the device must have fp64).
PeakRates measure_opencl_peaks(OpenCLContext& context, bool double_precision);

/// The peaks of this CPU with `threads` threads (each on its own share of the work, the rates
/// per second of each thread's CPU time, added), in float or double.
PeakRates measure_cpu_peaks(bool double_precision, unsigned threads = 1);

/// The roofline of a kernel that costs `ops` and moves `bytes_per_ray` per ray on a machine with
/// `peak`, in rays per second. Multiplies, additions and subtractions (PlanOperations::other)
/// take a multiply-add's slot each, as they do on the pipelines of today's CPUs and GPUs;
/// square roots and asin are weighted as divisions, which share the divider with them.
struct Roofline {
  double multiply_add = 0;    ///< peak fma / (fma + other flops)
  double division = 0;        ///< peak divisions / (square roots and divisions)
  double memory = 0;          ///< bandwidth / bytes per ray
  double bound() const;       ///< the least of the three
  const char* limit() const;  ///< "multiply-add", "division" or "memory": which one bounds
};
Roofline roofline(const PlanOperations& ops, double bytes_per_ray, const PeakRates& peak);

}  // namespace polyopt
