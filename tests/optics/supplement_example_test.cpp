// The usage example of the Polynomial Optics supplement, compiled exactly as printed there, and
// its numbers checked against the thick-lens formulas and the exact tracer.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

// The one header a user of the library includes.
#include "polyopt.h"

using namespace polyopt;

namespace {

/// Redirects std::cout into a string for as long as it lives (the example prints its system).
class CaptureCout {
 public:
  CaptureCout() : old_(std::cout.rdbuf(buffer_.rdbuf())) {}
  ~CaptureCout() { std::cout.rdbuf(old_); }
  std::string text() const { return buffer_.str(); }

 private:
  std::ostringstream buffer_;
  std::streambuf* old_;
};

/// The example's lens for the exact tracer, from the first vertex to the image plane.
Lens example_lens(double R1, double R2, double thickness, double image_distance) {
  Lens lens;
  Surface s1;
  s1.radius = R1;
  s1.thickness = thickness;
  s1.semi_diameter = 50;
  s1.material = OpticalMaterial("N-BK7");
  Surface s2;
  s2.radius = R2;
  s2.thickness = image_distance;
  s2.semi_diameter = 50;
  lens.surfaces = {s1, s2};
  return lens;
}

/// The two-plane ray from (xw, yw) on the plane dist0 before the first vertex to (xp, yp) on it.
RayIn two_plane_ray(const float in[4], double dist0) {
  const double ux = double(in[2]) - double(in[0]), uy = double(in[3]) - double(in[1]);
  const double len = std::sqrt(ux * ux + uy * uy + dist0 * dist0);
  RayIn r;
  r.x = in[2];
  r.y = in[3];
  r.dx = ux / len;
  r.dy = uy / len;
  r.lambda_nm = 550;
  return r;
}

}  // namespace

TEST_CASE("the supplement's usage example compiles as printed and gives its numbers", "[optics][supplement]") {
  CaptureCout capture;
  // ---- The supplement's snippet, verbatim ----
  // clang-format off
OpticalMaterial glass("N-BK7");
float lambda = 550; // nanometers
float n1 = glass.get_index(lambda);

float dist0 = 200, R1 = 100, R2 = -100,
thickness = 10;
System44f system = two_plane(dist0)
>> refract_spherical_5(R1, 1.f, n1)
>> propagate_5(thickness)
>> refract_spherical_5(R2, n1, 1.f);
float focal_dist = find_focus_X(system);
system = system >> propagate_5(focal_dist);
float magni = get_magnification_X(system);
std::cout << system; // output equations

// Define ray as world x y, pupil x y:
float ray_in[4] = {1, 2, 1, 2};
float ray_out[4];
system.evaluate(ray_in, ray_out);
  // clang-format on
  // ---- End of the snippet ----
  const std::string printed = capture.text();

  SECTION("N-BK7 at 550 nm") { CHECK(n1 == Approx(1.51852).margin(2e-5)); }

  SECTION("the focus and magnification the supplement's lens has") {
    CAPTURE(focal_dist, magni);
    CHECK(focal_dist == Approx(186.2).margin(0.05));
    CHECK(magni == Approx(-0.932).margin(0.0005));
    // The thick-lens formulas: focal length, principal planes (from their vertices, + toward
    // the image), and the Gaussian image of the object dist0 before the first vertex.
    const double n = glass.get_index(550), t = thickness;
    const double r1 = R1, r2 = R2;  // the supplement's floats, as doubles
    const double f = 1 / ((n - 1) * (1 / r1 - 1 / r2 + (n - 1) * t / (n * r1 * r2)));
    const double h1 = -f * (n - 1) * t / (n * r2), h2 = -f * (n - 1) * t / (n * r1);
    const double so = double(dist0) + h1, si = 1 / (1 / f - 1 / so);
    const double image_distance = si + h2, m = -si / so;
    CAPTURE(f, h1, h2, image_distance, m);
    CHECK(focal_dist == Approx(image_distance).margin(2e-3));
    CHECK(magni == Approx(m).margin(2e-5));
    // And paraxial() on the same lens.
    Lens lens = example_lens(R1, R2, thickness, focal_dist);
    lens.object_at_infinity = false;
    lens.object_distance_mm = dist0;
    const ParaxialData p = paraxial(lens, lambda);
    CHECK(p.x.image_distance == Approx(image_distance).epsilon(1e-9));
    CHECK(p.x.magnification == Approx(m).epsilon(1e-9));
  }

  SECTION("the printed equations") {
    // One line per output, "y0 = ..." to "y3 = ...", each a sum of terms in x0..x3.
    std::istringstream lines(printed);
    std::string line;
    int k = 0;
    while (std::getline(lines, line)) {
      CAPTURE(k, line.substr(0, 80));
      CHECK(line.rfind("y" + std::to_string(k) + " = ", 0) == 0);
      ++k;
    }
    CHECK(k == 4);
    std::ostringstream again;
    again << system;
    CHECK(again.str() == printed);
  }

  SECTION("the rays agree with the exact tracer to the degree-5 truncation error") {
    const Lens lens = example_lens(R1, R2, thickness, focal_dist);
    TraceOptions options;
    options.check_rims = false;
    std::vector<std::array<float, 4>> rays = {{1, 2, 1, 2}, {1, 2, 3, -1}, {0, 0, 5, 5}, {-3, 4, 2, -6}, {10, 0, 0, 0}};
    for (const auto& ray : rays) {
      float out[4];
      if (ray == std::array<float, 4>{1, 2, 1, 2}) {
        std::copy(ray_out, ray_out + 4, out);  // the snippet's own result
      } else {
        system.evaluate(ray.data(), out);
      }
      const TraceResult exact = trace_exact(lens, two_plane_ray(ray.data(), dist0), options);
      REQUIRE(exact.valid());
      const double ex = std::abs(double(out[0]) - exact.x), ey = std::abs(double(out[1]) - exact.y);
      const double edx = std::abs(double(out[2]) - exact.dx), edy = std::abs(double(out[3]) - exact.dy);
      CAPTURE(ray[0], ray[1], ray[2], ray[3], exact.x, exact.y, exact.dx, exact.dy, ex, ey, edx, edy);
      // Within 7 mm of the axis the degree-5 terms leave about 10 nm; float round-off adds ~1 nm.
      CHECK(ex < 2e-5);  // mm
      CHECK(ey < 2e-5);
      CHECK(edx < 2e-7);
      CHECK(edy < 2e-7);
    }
  }
}
