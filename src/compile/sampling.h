// Aperture sampling (docs/sampling.md): given a point on the sensor and a point
// on the aperture stop, find the ray through both, by Newton's method on the
// compiled polynomials and their derivative polynomials, with the weight that
// makes uniform stop sampling an unbiased estimate of the sensor irradiance.
// Also the exact reference (the same aiming with the exact tracer) and light
// tracing from an object point or direction through a stop point.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "compile/compiler.h"
#include "compile/sparse_poly.h"
#include "optics/surface.h"

namespace polyopt {

/// d p / d x_var: the exponent of `var` drops by one, the coefficient is
/// multiplied by it.
SparsePoly derivative(const SparsePoly& p, int var);

/// Why a sample has weight 0, or that it converged.
enum class SampleStatus {
  converged = 0,
  no_convergence = 1,             ///< Newton did not reach the tolerance (or left the valid rays)
  rim = 2,                        ///< the ray found is blocked by a rim (`surface`)
  total_internal_reflection = 3,  ///< exact only: the ray found fails by TIR at `surface`
  miss = 4,                       ///< exact only: the ray misses a surface
};

/// "converged", "no-convergence", "rim 3", "tir 5", "miss 2".
std::string describe(SampleStatus status, int surface);

struct ApertureSample {
  /// The ray in the convention of eval's input: for a forward lens the
  /// object-side ray on the first vertex plane (x, y, dx, dy), traced forward
  /// it lands on the sensor point; for a reverse lens the sensor ray (sensor x,
  /// y and the direction toward the object found).
  std::array<double, 4> ray{};
  /// pi * T * |det d(dx_s, dy_s)/d(u, v)|, (dx_s, dy_s) the direction at the
  /// sensor: the mean of weight * L over uniform (u, v) in the unit disc is the
  /// sensor irradiance (docs/sampling.md).
  double weight = 0;
  bool valid = false;
  int iterations = 0;  ///< Newton steps after the paraxial guess
  SampleStatus status = SampleStatus::no_convergence;
  int surface = -1;  ///< the blocking surface for rim / tir / miss
};

/// Light tracing: a ray from the scene through a stop point, and where it
/// lands.
struct LightSample {
  std::array<double, 4> ray{};     ///< the object-side ray on the first vertex plane
  std::array<double, 2> sensor{};  ///< where it lands on the sensor, mm
  /// Flux carried per unit source strength, for uniform (u, v)
  /// (docs/sampling.md): for an object point of intensity 1, pi * T * solid
  /// angle density at the object; for a direction at infinity of irradiance 1
  /// (perpendicular to the beam), pi * T * projected area density.
  double weight = 0;
  bool valid = false;
  int iterations = 0;
  SampleStatus status = SampleStatus::no_convergence;
  int surface = -1;
};

/// The Newton solver on one compiled lens: its polynomials' derivatives,
/// computed once.
class ApertureSampler {
 public:
  /// Throws Error when the lens has no aperture stop among its apertures.
  explicit ApertureSampler(const CompiledLens& compiled);
  /// `stop_uv` in the unit disc (a fraction of the stop radius times
  /// `stop_scale`, the stopping down: design f-number / wanted f-number, in (0,
  /// 1]).
  ApertureSample sample(const double sensor[2], const double stop_uv[2], double lambda_nm, double stop_scale = 1) const;
  /// Forward lenses: from the object point (x, y) at `object_distance_mm`
  /// before the first vertex, or, with object_distance_mm = 0, the direction
  /// (dx, dy) of an object at infinity.
  LightSample trace_light(const double object[2], double object_distance_mm, const double stop_uv[2], double lambda_nm,
                          double stop_scale = 1) const;
  double stop_radius() const { return stop_radius_; }
  const CompiledLens& compiled() const { return compiled_; }

 private:
  /// A polynomial as a dot product with the shared monomial table.
  struct Dot {
    std::vector<std::uint32_t> slot;
    std::vector<double> coefficient;
    double operator()(const double* m) const {
      double s = 0;
      for (std::size_t i = 0; i < slot.size(); ++i) s += coefficient[i] * m[slot[i]];
      return s;
    }
  };
  struct Differentiated {
    Dot p;
    std::array<Dot, 4> d;  ///< d p / d x, y, dx, dy
  };
  /// Every monomial that a value or a derivative uses, computed once per input
  /// as a lower one times one variable: the derivatives' monomials are among
  /// the values' (degree one less).
  std::size_t slot_of(const std::uint8_t* exponents, int num_vars);
  Dot dot(const SparsePoly& p);
  Differentiated differentiate(const SparsePoly& p);
  void fill_monomials(const double* in, double* m) const;
  /// Rim and obscuration tests of every aperture (of the stop only its
  /// obscuration); fills status/surface and returns false when blocked.
  bool passes_rims(const double* in, SampleStatus& status, int& surface) const;

  const CompiledLens& compiled_;
  std::size_t stop_ = 0;
  double stop_radius_ = 0;
  std::array<Differentiated, 4> main_;  ///< x, y, dx, dy at the output plane
  std::array<Differentiated, 2> stop_xy_;
  std::map<std::vector<std::uint8_t>, std::size_t> slot_index_;
  std::vector<std::uint32_t> parent_;  ///< slot k = parent_[k] * input var_[k]; slot 0 is 1
  std::vector<std::uint8_t> var_;
};

/// sample_aperture of the issue: ApertureSampler(compiled).sample(...), for
/// one-off calls.
ApertureSample sample_aperture(const CompiledLens& compiled, const double sensor[2], const double stop_uv[2],
                               double lambda_nm, double stop_scale = 1);

/// The same aiming with the exact tracer (the reference): the sensor-side
/// direction that reaches the stop point, found on the lens as seen from the
/// sensor (reversed_lens) by ray_aiming's Newton, walked out from the chief
/// ray; the weight's Jacobian by central differences. `lens` is the
/// prescription `compiled` was made from.
class ExactApertureSampler {
 public:
  ExactApertureSampler(const Lens& lens, const CompiledLens& compiled);
  ApertureSample sample(const double sensor[2], const double stop_uv[2], double lambda_nm, double stop_scale = 1) const;
  double stop_radius() const { return stop_radius_; }
  /// The sensor irradiance for unit radiance by brute force: `n` x `n`
  /// sensor-side directions (dx, dy) on a grid over the box of those that pass,
  /// each traced exactly through the lens (rims, stop scaled): the sum of T
  /// times the grid cell (docs/sampling.md).
  double brute_force_irradiance(const double sensor[2], double lambda_nm, double stop_scale, int n) const;
  /// Light tracing with the exact tracer (the reference of ApertureSampler::trace_light, the same
  /// arguments): the point on the first vertex plane whose ray from the object crosses the stop
  /// point, by ray_aiming's Newton walked out from the chief ray, traced to the sensor; the
  /// area per (u, v) by central differences. Any lens (a reverse compile is traced forward).
  LightSample trace_light(const double object[2], double object_distance_mm, const double stop_uv[2], double lambda_nm,
                          double stop_scale = 1) const;

 private:
  Lens from_sensor_;  ///< the lens seen from the sensor: input plane = the
                      ///< sensor plane
  Lens forward_;      ///< the prescription (for the forward check)
  TraceOptions forward_options_;
  bool reverse_ = false;
  std::size_t stop_surface_ = 0;  ///< index of the stop in from_sensor_
  double sensor_to_stop_mm_ = 0;  ///< axial distance from the sensor to the stop
  double stop_radius_ = 0;
};

/// The stop scale for f-number `fstop` on `compiled` (its paraxial f-number /
/// fstop); throws Error naming `where` when fstop is not a finite number at
/// least the lens's own f-number.
double stop_scale_for_fstop(const CompiledLens& compiled, double fstop, const std::string& where);

}  // namespace polyopt
