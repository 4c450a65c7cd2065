// The calibration kernels (device/calibration.h): their rates are positive and finite on the
// CPU and on PoCL, and the roofline is the least of its three bounds. No test asserts a speed.
#include "device/calibration.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "base/error.h"

namespace polyopt {
namespace {

void check_rates(const PeakRates& p) {
  INFO(p.where << ": " << p.fma_per_second << " fma/s, " << p.divisions_per_second << " divisions/s, "
               << p.bytes_per_second << " bytes/s");
  CHECK(!p.where.empty());
  CHECK(std::isfinite(p.fma_per_second));
  CHECK(p.fma_per_second > 0);
  CHECK(std::isfinite(p.divisions_per_second));
  CHECK(p.divisions_per_second > 0);
  CHECK(std::isfinite(p.bytes_per_second));
  CHECK(p.bytes_per_second > 0);
}

TEST_CASE("calibration: the CPU's peaks are positive and finite, in float and double, 1 and 2 threads",
          "[calibration]") {
  for (bool double_precision : {false, true}) {
    const PeakRates one = measure_cpu_peaks(double_precision, 1);
    check_rates(one);
    CHECK(one.where.find(double_precision ? "double" : "float") != std::string::npos);
  }
  const PeakRates two = measure_cpu_peaks(true, 2);
  check_rates(two);
  CHECK(two.where.find("2 threads") != std::string::npos);
  CHECK_THROWS_AS(measure_cpu_peaks(true, 0), Error);
}

TEST_CASE("calibration: the OpenCL device's peaks are positive and finite", "[calibration][pocl]") {
  OpenCLContext context;
  check_rates(measure_opencl_peaks(context, false));
  if (context.info().fp64) check_rates(measure_opencl_peaks(context, true));
}

TEST_CASE("calibration: the roofline is the least of the multiply-add, division and memory bounds", "[calibration]") {
  PeakRates peak;
  peak.fma_per_second = 1e11;
  peak.divisions_per_second = 1e9;
  peak.bytes_per_second = 1e10;
  PlanOperations ops;
  ops.fma = 300;
  ops.other = 100;
  const double bytes = 44;

  // 1e11 / 400 = 2.5e8 rays/s by the multiply-adds, 1e10 / 44 = 2.27e8 by memory: memory bounds.
  Roofline r = roofline(ops, bytes, peak);
  CHECK(r.multiply_add == Approx(2.5e8));
  CHECK(r.memory == Approx(1e10 / 44));
  CHECK(std::isinf(r.division));
  CHECK(r.bound() == Approx(1e10 / 44));
  CHECK(std::string(r.limit()) == "memory");

  // Four divisions: 2.5e8 rays/s by the divider, above the memory bound; twenty: 5e7, below.
  ops.sqrt_div = 4;
  CHECK(std::string(roofline(ops, bytes, peak).limit()) == "memory");
  ops.sqrt_div = 20;
  r = roofline(ops, bytes, peak);
  CHECK(r.bound() == Approx(5e7));
  CHECK(std::string(r.limit()) == "division");

  // Without memory traffic the multiply-adds bound.
  ops.sqrt_div = 0;
  r = roofline(ops, 0, peak);
  CHECK(r.bound() == Approx(2.5e8));
  CHECK(std::string(r.limit()) == "multiply-add");
}

}  // namespace
}  // namespace polyopt
