// The renderer's random numbers: a counter-based generator, a hash of (seed, pixel, sample,
// dimension), so every sample's sensor and stop points depend only on those four, never on the
// order the work is done in. kernels/render.cl has the same function for the device, so the CPU
// and the device renders with one seed draw the same points (and so do the polynomial and the
// exact render).
#pragma once

#include <cmath>
#include <cstdint>

namespace polyopt {

/// The finaliser of SplitMix64 (Steele, Lea, Flood 2014): a bijection on 64 bits whose every
/// output bit depends on every input bit.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// Uniform in [0, 1) for dimension `dim` (0..3) of sample `sample` of pixel `pixel`. 24 bits, so
/// the value is exactly a float and the float kernel draws the same number.
constexpr double sample_uniform(std::uint64_t seed, std::uint64_t pixel, std::uint64_t sample, unsigned dim) {
  const std::uint64_t h = mix64(mix64(mix64(seed + 0x9E3779B97F4A7C15ull) ^ pixel) ^ (4 * sample + dim));
  return static_cast<double>(h >> 40) * (1.0 / 16777216.0);
}

/// A sample's sensor point (mm) in pixel (x, y) of a width x height picture of the sensor
/// (sensor_w x sensor_h mm), and its stop point in the unit disc (uniform by area).
/// The picture is upright: the lens inverts it on the sensor.
struct PixelSample {
  double sensor[2];
  double stop[2];
};
inline PixelSample pixel_sample(std::uint64_t seed, int x, int y, int sample, int width, int height, double sensor_w,
                                double sensor_h) {
  const std::uint64_t pixel = static_cast<std::uint64_t>(y) * width + x;
  PixelSample s;
  s.sensor[0] = -((x + sample_uniform(seed, pixel, sample, 0)) / width - 0.5) * sensor_w;
  s.sensor[1] = ((y + sample_uniform(seed, pixel, sample, 1)) / height - 0.5) * sensor_h;
  const double r = std::sqrt(sample_uniform(seed, pixel, sample, 2));
  const double phi = 2 * M_PI * sample_uniform(seed, pixel, sample, 3);
  s.stop[0] = r * std::cos(phi);
  s.stop[1] = r * std::sin(phi);
  return s;
}

}  // namespace polyopt
