// The shared ray-transfer formula (src/optics/ray_transfer.h) in double, through the exact tracer
// and through transfer::interface itself, against closed forms: the Fresnel transmittances of a
// flat interface for s and p and their mean, the hit point of conics and aspheres against their
// analytic sag, the refracted direction by Snell's law, and total internal reflection at the
// critical angle.
#include "optics/ray_transfer.h"

#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <vector>

#include "optics/tracer.h"
#include "surface_builder.h"

using namespace polyopt;
using polyopt::test::surface;

namespace {

const double kPi = std::acos(-1.0);

/// Textbook Fresnel power transmittances of an interface from index n1 to n2 at incidence
/// angle theta_i (Born & Wolf 1.5.3, from the amplitude transmission coefficients):
/// t_s = 2 n1 cos_i / (n1 cos_i + n2 cos_t), t_p = 2 n1 cos_i / (n2 cos_i + n1 cos_t),
/// T = (n2 cos_t) / (n1 cos_i) t^2.
struct Fresnel {
  double s, p;
  double mean() const { return 0.5 * (s + p); }
};
Fresnel fresnel_textbook(double n1, double n2, double theta_i) {
  const double cos_i = std::cos(theta_i);
  const double theta_t = std::asin(n1 / n2 * std::sin(theta_i));
  const double cos_t = std::cos(theta_t);
  const double ts = 2 * n1 * cos_i / (n1 * cos_i + n2 * cos_t);
  const double tp = 2 * n1 * cos_i / (n2 * cos_i + n1 * cos_t);
  const double ratio = (n2 * cos_t) / (n1 * cos_i);
  return {ratio * ts * ts, ratio * tp * tp};
}

/// Fresnel's sine and tangent laws for the reflectances, written with the angles only:
/// R_s = sin^2(i - t) / sin^2(i + t), R_p = tan^2(i - t) / tan^2(i + t).
Fresnel reflectance_by_angles(double n1, double n2, double theta_i) {
  const double theta_t = std::asin(n1 / n2 * std::sin(theta_i));
  const double rs = std::sin(theta_i - theta_t) / std::sin(theta_i + theta_t);
  const double rp = std::tan(theta_i - theta_t) / std::tan(theta_i + theta_t);
  return {rs * rs, rp * rp};
}

/// A rotationally symmetric even asphere: curvature c, conic k, A4, A6, ...
struct Asphere {
  double c, k;
  std::vector<double> a;
};

/// The sag z(h) = (1 - sqrt(1 - (1 + k) c^2 h^2)) / ((1 + k) c) + sum A_{2j+4} h^(2j+4)
/// (c h^2 / 2 for the paraboloid k = -1), and its derivative dz/dh.
double sag_of(const Asphere& p, double h) {
  double z = p.k == -1 ? p.c * h * h / 2 : (1 - std::sqrt(1 - (1 + p.k) * p.c * p.c * h * h)) / ((1 + p.k) * p.c);
  for (std::size_t j = 0; j < p.a.size(); ++j) z += p.a[j] * std::pow(h, 2.0 * j + 4);
  return z;
}
double slope_of(const Asphere& p, double h) {
  double d = p.c * h / std::sqrt(1 - (1 + p.k) * p.c * p.c * h * h);
  for (std::size_t j = 0; j < p.a.size(); ++j) d += (2.0 * j + 4) * p.a[j] * std::pow(h, 2.0 * j + 3);
  return d;
}

Surface surface_of(const Asphere& p, double sd, OpticalMaterial m) {
  Surface s = surface(1 / p.c, 20, sd, m);
  s.conic = p.k;
  s.aspheric = p.a;
  return s;
}

/// transfer::interface on `ray`, recording the hit point the rim test sees.
struct Step {
  BlockReason reason;
  PlaneRay<double> out;
  double hit_x = NAN, hit_y = NAN, transmittance = NAN;
};
Step step(const Surface& s, PlaneRay<double> ray, double n1, double n2) {
  Step r;
  InterfaceHit<double> hit;
  r.reason = transfer::interface(s, ray, n1, n2, hit, [&](double x, double y) {
    r.hit_x = x;
    r.hit_y = y;
    return BlockReason::none;
  });
  r.out = ray;
  r.transmittance = hit.transmittance;
  return r;
}

using Vec = std::array<double, 3>;
Vec cross(const Vec& a, const Vec& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

}  // namespace

TEST_CASE("ray_transfer: Fresnel transmittance of a flat interface at oblique incidence, s and p", "[tracer]") {
  for (double n : {1.5, 1.8}) {
    // One flat surface into glass: the tracer's transmittance is this interface's.
    Lens lens;
    lens.surfaces = {surface(0, 10, 100, OpticalMaterial::constant(n))};
    const double brewster = std::atan(n);
    std::vector<double> angles = {brewster};
    for (double deg : {5.0, 20.0, 35.0, 50.0, 65.0, 80.0, 88.0}) angles.push_back(deg * kPi / 180);
    for (double theta : angles) {
      const TraceResult r = trace_exact(lens, RayIn{0, 0, std::sin(theta), 0, 550});
      REQUIRE(r.valid());
      const Fresnel t = fresnel_textbook(1.0, n, theta);
      const Fresnel rr = reflectance_by_angles(1.0, n, theta);
      CAPTURE(n, theta * 180 / kPi, r.transmittance, t.s, t.p);
      // The two textbook forms agree (energy conservation, T + R = 1 for each polarisation).
      REQUIRE(t.s + rr.s == Approx(1.0).epsilon(1e-12));
      REQUIRE(t.p + rr.p == Approx(1.0).epsilon(1e-12));
      // Unpolarised light, as polyopt uses it: the mean of s and p.
      CHECK(r.transmittance == Approx(t.mean()).epsilon(1e-12));
      // The p part alone: what is left of the mean once the textbook s part is taken out.
      CHECK(2 * r.transmittance - t.s == Approx(t.p).epsilon(1e-11));
      // The same ray along y: the Fresnel terms do not depend on the plane of incidence.
      const TraceResult ry = trace_exact(lens, RayIn{0, 0, 0, std::sin(theta), 550});
      CHECK(ry.transmittance == Approx(r.transmittance).epsilon(1e-14));
    }
    // At Brewster's angle p is transmitted whole, so the tracer's value is (1 + T_s) / 2: the s
    // part alone.
    const TraceResult b = trace_exact(lens, RayIn{0, 0, std::sin(brewster), 0, 550});
    const double ts = 1 - std::pow(std::cos(2 * brewster), 2);  // R_s = cos^2(2 theta_B) there
    CAPTURE(n, b.transmittance, ts);
    CHECK(b.transmittance == Approx(0.5 * (1 + ts)).epsilon(1e-12));
  }
}

TEST_CASE("ray_transfer: Fresnel transmittance from glass into air, below the critical angle", "[tracer]") {
  const double n = 1.6;
  const Surface exit = surface(0, 10, 100);
  const double critical = std::asin(1 / n);
  for (double f : {0.0, 0.3, 0.6, 0.9, 0.99}) {
    const double theta = f * critical;
    const Step s = step(exit, PlaneRay<double>{1, -2, std::sin(theta), 0, 1.0}, n, 1.0);
    REQUIRE(s.reason == BlockReason::none);
    const Fresnel t = fresnel_textbook(n, 1.0, theta);
    CAPTURE(theta * 180 / kPi, s.transmittance, t.s, t.p);
    CHECK(s.transmittance == Approx(t.mean()).epsilon(1e-11));
    // Reciprocity: the same pair of angles from the air side gives the same transmittances.
    const double outside = std::asin(n * std::sin(theta));
    CHECK(fresnel_textbook(1.0, n, outside).mean() == Approx(t.mean()).epsilon(1e-11));
    // Snell's law on the flat face: n sin(theta_i) = sin(theta_t), and the ray leaves from the
    // point it hit.
    CHECK(s.out.dx == Approx(n * std::sin(theta)).epsilon(1e-14));
    CHECK(s.out.x == Approx(1.0).epsilon(1e-14));
    CHECK(s.out.y == Approx(-2.0).epsilon(1e-14));
  }
}

TEST_CASE("ray_transfer: a ray parallel to the axis at height h hits a conic or asphere at z = sag(h)", "[tracer]") {
  const double n = 1.7;
  const std::vector<Asphere> profiles = {
      {1 / 40.0, 0, {}},             // sphere
      {1 / 40.0, -1, {}},            // paraboloid
      {1 / 40.0, -2.5, {}},          // hyperboloid
      {1 / 40.0, -0.6, {}},          // prolate ellipsoid
      {-1 / 30.0, 1.5, {}},          // oblate ellipsoid, concave
      {1 / 40.0, 0, {2e-5, -3e-8}},  // aspheric sphere
      {-1 / 35.0, -1.2, {-1e-5, 4e-8, -1e-11}},
  };
  for (std::size_t i = 0; i < profiles.size(); ++i) {
    const Asphere& p = profiles[i];
    const Surface s = surface_of(p, 15, OpticalMaterial::constant(n));
    for (double h : {1.0, 4.0, 8.0, 12.0}) {
      const Step st = step(s, PlaneRay<double>{h, 0, 0, 0, 1.0}, 1.0, n);
      REQUIRE(st.reason == BlockReason::none);
      // Refraction by Snell's law at a normal tilted by alpha = atan(dz/dh): the ray leaves at
      // theta_t - alpha to the axis, theta_t = asin(sin(alpha) / n).
      const double alpha = std::atan(slope_of(p, h));
      const double expected_dx = std::sin(std::asin(std::sin(alpha) / n) - alpha);
      // The tracer expresses the refracted ray on the vertex plane, so the hit's z is how far
      // back along the new direction that plane lies from the hit point.
      const double dz = std::sqrt(1 - st.out.dx * st.out.dx);
      const double z = (st.hit_x - st.out.x) * dz / st.out.dx;
      CAPTURE(i, h, st.hit_x, z, sag_of(p, h), st.out.dx, expected_dx);
      CHECK(st.hit_x == h);
      CHECK(st.hit_y == 0);
      CHECK(z == Approx(sag_of(p, h)).epsilon(1e-10));
      CHECK(st.out.dx == Approx(expected_dx).epsilon(1e-12));
      CHECK(st.out.dy == 0);
    }
  }
}

TEST_CASE("ray_transfer: skew rays meet the surface on its sag and refract by the vector Snell law", "[tracer]") {
  const double n1 = 1.0, n2 = 1.62;
  const std::vector<Asphere> profiles = {{1 / 25.0, 0, {}}, {-1 / 30.0, -0.7, {}}, {1 / 45.0, -1, {3e-5, -2e-8}}};
  for (std::size_t i = 0; i < profiles.size(); ++i) {
    const Asphere& p = profiles[i];
    const Surface s = surface_of(p, 15, OpticalMaterial::constant(n2));
    for (const auto& in : {PlaneRay<double>{3, -2, 0.1, 0.05, 1.0}, PlaneRay<double>{-6, 4, -0.2, 0.3, 1.0},
                           PlaneRay<double>{0.5, 7, 0.25, -0.15, 1.0}}) {
      const Step st = step(s, in, n1, n2);
      REQUIRE(st.reason == BlockReason::none);
      // The hit lies on the incoming line, at z = t dz for the t that reaches it ...
      const Vec d = {in.dx, in.dy, std::sqrt(1 - in.dx * in.dx - in.dy * in.dy)};
      const double t = (st.hit_x - in.x) / d[0];
      CHECK(st.hit_y == Approx(in.y + t * d[1]).epsilon(1e-12));
      // ... and on the surface.
      const double h = std::hypot(st.hit_x, st.hit_y);
      const double z = t * d[2];
      CAPTURE(i, in.x, in.y, st.hit_x, st.hit_y, z, sag_of(p, h));
      CHECK(z == Approx(sag_of(p, h)).epsilon(1e-10));
      // Snell's law: n1 (d x N) = n2 (d' x N), with N the analytic normal (-z'(h) x/h, -z'(h) y/h, 1).
      const double m = slope_of(p, h);
      const Vec normal = {-m * st.hit_x / h, -m * st.hit_y / h, 1};
      const Vec o = {st.out.dx, st.out.dy, std::sqrt(1 - st.out.dx * st.out.dx - st.out.dy * st.out.dy)};
      const Vec before = cross(d, normal), after = cross(o, normal);
      for (int k = 0; k < 3; ++k) CHECK(n1 * before[k] == Approx(n2 * after[k]).margin(1e-12));
      // The refracted ray passes through the hit point: back on the vertex plane by z along it.
      CHECK(st.out.x + z * o[0] / o[2] == Approx(st.hit_x).epsilon(1e-12));
      CHECK(st.out.y + z * o[1] / o[2] == Approx(st.hit_y).epsilon(1e-12));
    }
  }
}

TEST_CASE("ray_transfer: total internal reflection at and past the critical angle, not before it", "[tracer]") {
  // A flat face from glass into air: the ray meets it at theta with sin(theta) = dx. At the
  // critical angle, sin(theta_c) = 1 / n, the refracted ray would graze the face with T = 0: the
  // light is all reflected.
  const Surface exit = surface(0, 10, 100);
  // Exactly at it: n = 2, sin(theta_c) = 1 / 2 and 1 - dx^2 = 3 / 4 are doubles. (Elsewhere
  // "exactly" is decided by the rounding of 1 - mu^2, a few units in the last place.)
  CHECK(step(exit, PlaneRay<double>{0, 0, 0.5, 0, 1.0}, 2.0, 1.0).reason == BlockReason::total_internal_reflection);
  CHECK(step(exit, PlaneRay<double>{0, 0, 0, 0.5, 1.0}, 2.0, 1.0).reason == BlockReason::total_internal_reflection);
  for (double n : {2.0, 1.5, 1.8, 1.7}) {
    const double critical_dx = 1 / n;
    CAPTURE(n, critical_dx);
    // The double nearest the critical angle is within rounding of it: the ray is reflected or
    // passes, but is never lost as a miss.
    const BlockReason nearest = step(exit, PlaneRay<double>{0, 0, critical_dx, 0, 1.0}, n, 1.0).reason;
    CHECK((nearest == BlockReason::total_internal_reflection || nearest == BlockReason::none));
    for (double past : {critical_dx * (1 + 1e-12), critical_dx * (1 + 1e-9), 0.9}) {
      CAPTURE(past);
      CHECK(step(exit, PlaneRay<double>{0, 0, past, 0, 1.0}, n, 1.0).reason == BlockReason::total_internal_reflection);
      CHECK(step(exit, PlaneRay<double>{0, 0, 0, past, 1.0}, n, 1.0).reason == BlockReason::total_internal_reflection);
    }
    // Just before it the ray passes, grazing, with almost nothing transmitted.
    const double before = critical_dx * (1 - 1e-9);
    const Step b = step(exit, PlaneRay<double>{0, 0, before, 0, 1.0}, n, 1.0);
    REQUIRE(b.reason == BlockReason::none);
    CHECK(b.out.dx == Approx(n * before).epsilon(1e-14));
    CHECK(b.transmittance > 0);
    CHECK(b.transmittance == Approx(fresnel_textbook(n, 1.0, std::asin(before)).mean()).epsilon(1e-5));
  }

  // Through a lens: a parallel ray in glass of index 2 meets a sphere of radius 8 at
  // sin(theta) = h / 8, so the critical height is 4 mm.
  Lens lens;
  lens.surfaces = {surface(0, 5, 20, OpticalMaterial::constant(2.0)), surface(-8, 10, 7.9)};
  const TraceResult past = trace_exact(lens, RayIn{4 * (1 + 1e-9), 0, 0, 0, 550});
  CHECK(past.reason == BlockReason::total_internal_reflection);
  CHECK(past.surface == 1);
  CHECK(std::isnan(past.transmittance));
  const TraceResult before = trace_exact(lens, RayIn{0, 4 * (1 - 1e-9), 0, 0, 550});
  CAPTURE(to_string(before.reason));
  CHECK(before.valid());
}
