// Tests of the optical elements (src/optics/elements.h): each is the Taylor expansion of its
// exact formula, so its error on rays scaled by s falls like s^(order), order the degree of the
// first term it leaves out; the elements compose into the lens that trace_lens expands directly;
// special cases (flat directions of cylinders, aspheres without asphericity) reduce to simpler
// elements.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "optics/elements.h"
#include "optics/lens_trace.h"
#include "optics/material.h"
#include "optics/ray_transfer.h"
#include "optics/surface.h"
#include "optics/tracer.h"
#include "poly/composition.h"

using namespace polyopt;

namespace {

using Ray = std::array<double, 4>;  // x, y, dx, dy
using Reference = std::function<Ray(const Ray&)>;

Ray evaluate(const System44d& s, const Ray& r) {
  Ray out;
  s.evaluate(r.data(), out.data());
  return out;
}

Ray scaled(const Ray& r, double s) { return {r[0] * s, r[1] * s, r[2] * s, r[3] * s}; }

double max_error(const Ray& a, const Ray& b) {
  double e = 0;
  for (int k = 0; k < 4; ++k) e = std::max(e, std::abs(a[k] - b[k]));
  return e;
}

std::string text(const std::vector<double>& v) {
  std::ostringstream os;
  os.precision(3);
  for (double x : v) os << x << " ";
  return os.str();
}

/// The elements are odd maps of the ray (mirroring the ray through the axis mirrors the
/// result), so their expansions have odd terms only: truncated at an odd degree d the first
/// term left out has degree d + 2, at an even one d + 1.
int expected_order(int degree) { return degree % 2 == 1 ? degree + 2 : degree + 1; }

struct Convergence {
  double order = 0;
  std::vector<double> s, errors;
};

/// Fits err(s) ~ C s^order (least squares on log-log) for the rays s * base, s from 1 down to 1/2.
Convergence convergence(const System44d& system, const Reference& exact, const Ray& base) {
  Convergence c;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const int n = 5;
  for (int k = 0; k < n; ++k) {
    const double s = std::pow(2.0, -k / 4.0);
    const Ray r = scaled(base, s);
    const double e = max_error(evaluate(system, r), exact(r));
    c.s.push_back(s);
    c.errors.push_back(e);
    const double lx = std::log(s), ly = std::log(e);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  c.order = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  return c;
}

/// Checks the order of convergence of make(d) to `exact` for each degree, and that the error
/// at the largest ray shrinks as the degree grows.
void check_convergence(const std::string& name, const std::function<System44d(int)>& make, const Reference& exact,
                       const Ray& base, const std::vector<int>& degrees) {
  double previous_error = INFINITY;
  for (int degree : degrees) {
    const System44d system = make(degree);
    const Convergence c = convergence(system, exact, base);
    const std::string errors = text(c.errors);
    CAPTURE(name, degree, c.order, expected_order(degree), errors);
    CHECK(system.degree() == degree);
    CHECK(std::abs(c.order - expected_order(degree)) < 0.35);
    // Far above round-off, else the fit measures noise.
    CHECK(c.errors.back() > 1e-11);
    CHECK(c.errors.front() <= previous_error);
    previous_error = c.errors.front();
  }
}

// --- Exact references, written independently of src/optics ----------------------------------

/// x' = x + t dx / dz.
Ray exact_propagate(const Ray& r, double t) {
  const double dz = std::sqrt(1 - r[2] * r[2] - r[3] * r[3]);
  return {r[0] + t * r[2] / dz, r[1] + t * r[3] / dz, r[2], r[3]};
}

/// The ray from (xw, yw, -dist) to (xp, yp, 0).
Ray exact_two_plane(const Ray& r, double dist) {
  const double ux = r[2] - r[0], uy = r[3] - r[1];
  const double len = std::sqrt(ux * ux + uy * uy + dist * dist);
  return {r[2], r[3], ux / len, uy / len};
}

/// A sphere (or a cylinder: mx, my pick the curved coordinates) of radius R with its centre at
/// (0, 0, R): intersect, refract (vector Snell's law) or reflect, back to the vertex plane.
Ray exact_sphere(const Ray& r, double R, double n1, double n2, bool reflect, double mx = 1, double my = 1) {
  const double d[3] = {r[2], r[3], std::sqrt(1 - r[2] * r[2] - r[3] * r[3])};
  // |(mx x, my y, z - R)|^2 = R^2 along p = (x, y, 0) + t d.
  const double a = mx * d[0] * d[0] + my * d[1] * d[1] + d[2] * d[2];
  const double b = mx * r[0] * d[0] + my * r[1] * d[1] - R * d[2];
  const double c = mx * r[0] * r[0] + my * r[1] * r[1];
  const double disc = b * b - a * c;
  const double t = -c / (b + (b < 0 ? -1.0 : 1.0) * std::sqrt(disc));
  const double p[3] = {r[0] + t * d[0], r[1] + t * d[1], t * d[2]};
  double nv[3] = {mx * p[0] / R, my * p[1] / R, (p[2] - R) / R};
  const double nn = std::sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
  for (double& v : nv) v /= nn;
  double dn = d[0] * nv[0] + d[1] * nv[1] + d[2] * nv[2];
  if (dn > 0) {  // orient the normal against the ray
    for (double& v : nv) v = -v;
    dn = -dn;
  }
  double o[3];
  if (reflect) {
    for (int k = 0; k < 3; ++k) o[k] = d[k] - 2 * dn * nv[k];
  } else {
    const double eta = n1 / n2, cos_i = -dn;
    const double cos_t = std::sqrt(1 - eta * eta * (1 - cos_i * cos_i));
    for (int k = 0; k < 3; ++k) o[k] = eta * d[k] + (eta * cos_i - cos_t) * nv[k];
  }
  const double back = p[2] / o[2];
  return {p[0] - back * o[0], p[1] - back * o[1], o[0], o[1]};
}

Surface make_surface(double R, Profile profile = Profile::rotational, bool reflect = false, double n2 = 1.0,
                     double k = 0.0, std::vector<double> aspheric = {}) {
  Surface s;
  s.radius = R;
  s.profile = profile;
  s.reflect = reflect;
  s.conic = k;
  s.aspheric = std::move(aspheric);
  s.semi_diameter = 1e3;
  s.material = OpticalMaterial::constant(n2);
  return s;
}

/// The library's exact step for one surface (ray_transfer.h in double).
Reference transfer_reference(const Surface& surface, double n1, double n2) {
  return [surface, n1, n2](const Ray& r) {
    PlaneRay<double> ray{r[0], r[1], r[2], r[3], 1.0};
    InterfaceHit<double> hit;
    const BlockReason b = transfer::interface(surface, ray, n1, n2, hit);
    if (b != BlockReason::none) return Ray{NAN, NAN, NAN, NAN};
    return Ray{ray.x, ray.y, ray.dx, ray.dy};
  };
}

/// The exact tracer on a lens of one surface (air before it), read on its vertex plane.
Reference tracer_reference(const Surface& surface) {
  Lens lens;
  lens.surfaces = {surface};
  lens.surfaces[0].thickness = 0;
  return [lens](const Ray& r) {
    RayIn in;
    in.x = r[0];
    in.y = r[1];
    in.dx = r[2];
    in.dy = r[3];
    TraceOptions options;
    options.check_rims = false;
    options.image_distance_mm = 0;
    const TraceResult out = trace_exact(lens, in, options);
    return Ray{out.x, out.y, out.dx, out.dy};
  };
}

const std::vector<int> kDegrees = {1, 2, 3, 4, 5};
const std::vector<int> kDegreesTo7 = {1, 2, 3, 4, 5, 7};

template <class S, int I, int O>
double max_coefficient_diff(const TruncPolySystem<S, I, O>& a, const TruncPolySystem<S, I, O>& b) {
  double m = 0;
  for (int k = 0; k < O; ++k) {
    if (a[k].degree() != b[k].degree()) return INFINITY;
    for (std::size_t i = 0; i < a[k].size(); ++i)
      m = std::max(m, std::abs(static_cast<double>(a[k][i]) - static_cast<double>(b[k][i])));
  }
  return m;
}

}  // namespace

TEST_CASE("the independent exact references agree with the library's exact tracer", "[optics][elements]") {
  // Checked once here, so that the convergence tests below may use either.
  const std::vector<Ray> rays = {{3, -2, 0.05, 0.1}, {-8, 5, -0.2, 0.03}, {0.5, 12, 0.1, -0.25}, {0, 0, 0, 0}};
  for (const Ray& r : rays) {
    CAPTURE(r[0], r[1], r[2], r[3]);
    const Ray sphere = exact_sphere(r, 50, 1, 1.6, false);
    const Ray traced = tracer_reference(make_surface(50, Profile::rotational, false, 1.6))(r);
    CHECK(max_error(sphere, traced) < 1e-12);
    const Ray concave = exact_sphere(r, -40, 1.5, 1, false);
    CHECK(max_error(concave, transfer_reference(make_surface(-40), 1.5, 1)(r)) < 1e-12);
    const Ray mirror = exact_sphere(r, -80, 1, 1, true);
    CHECK(max_error(mirror, tracer_reference(make_surface(-80, Profile::rotational, true))(r)) < 1e-12);
    const Ray cyl_x = exact_sphere(r, 40, 1, 1.6, false, 1, 0);
    CHECK(max_error(cyl_x, tracer_reference(make_surface(40, Profile::cylindrical_x, false, 1.6))(r)) < 1e-12);
    const Ray cyl_y = exact_sphere(r, -60, 1, 1, true, 0, 1);
    CHECK(max_error(cyl_y, tracer_reference(make_surface(-60, Profile::cylindrical_y, true))(r)) < 1e-12);
  }
}

TEST_CASE("propagate and two_plane converge to the exact maps like s^(order)", "[optics][elements][convergence]") {
  check_convergence(
      "propagate(25)", [](int d) { return propagate(25.0, d); }, [](const Ray& r) { return exact_propagate(r, 25); },
      {2, -1, 0.3, 0.2}, kDegreesTo7);
  check_convergence(
      "propagate(-15)", [](int d) { return propagate(-15.0, d); }, [](const Ray& r) { return exact_propagate(r, -15); },
      {2, -1, -0.25, 0.35}, kDegrees);
  check_convergence(
      "two_plane(100)", [](int d) { return two_plane(100.0, d); }, [](const Ray& r) { return exact_two_plane(r, 100); },
      {30, -20, 10, 5}, kDegreesTo7);
}

TEST_CASE("spherical elements converge to the exact surface like s^(order)", "[optics][elements][convergence]") {
  check_convergence(
      "refract_spherical(50, 1, 1.5)", [](int d) { return refract_spherical(50, 1, 1.5, d); },
      [](const Ray& r) { return exact_sphere(r, 50, 1, 1.5, false); }, {10, -6, 0.15, 0.1}, kDegreesTo7);
  check_convergence(
      "refract_spherical(-30, 1.7, 1)", [](int d) { return refract_spherical(-30, 1.7, 1, d); },
      transfer_reference(make_surface(-30), 1.7, 1), {-3, 2.5, 0.06, -0.07}, kDegrees);
  check_convergence(
      "reflect_spherical(-80)", [](int d) { return reflect_spherical(-80, d); },
      tracer_reference(make_surface(-80, Profile::rotational, true)), {12, 7, -0.1, 0.15}, kDegreesTo7);
  check_convergence(
      "reflect_spherical(120)", [](int d) { return reflect_spherical(120, d); },
      [](const Ray& r) { return exact_sphere(r, 120, 1, 1, true); }, {20, -10, 0.2, 0.1}, kDegrees);
}

TEST_CASE("cylindrical elements converge to the exact surface like s^(order)", "[optics][elements][convergence]") {
  check_convergence(
      "refract_cylindrical_x(40, 1, 1.6)", [](int d) { return refract_cylindrical_x(40, 1, 1.6, d); },
      [](const Ray& r) { return exact_sphere(r, 40, 1, 1.6, false, 1, 0); }, {8, -6, 0.12, 0.15}, kDegreesTo7);
  check_convergence(
      "refract_cylindrical_y(-45, 1, 1.5)", [](int d) { return refract_cylindrical_y(-45, 1, 1.5, d); },
      tracer_reference(make_surface(-45, Profile::cylindrical_y, false, 1.5)), {6, 9, -0.1, 0.12}, kDegrees);
  check_convergence(
      "reflect_cylindrical_x(60)", [](int d) { return reflect_cylindrical_x(60, d); },
      [](const Ray& r) { return exact_sphere(r, 60, 1, 1, true, 1, 0); }, {10, 5, 0.15, -0.1}, kDegrees);
  check_convergence(
      "reflect_cylindrical_y(-70)", [](int d) { return reflect_cylindrical_y(-70, d); },
      tracer_reference(make_surface(-70, Profile::cylindrical_y, true)), {-4, 12, 0.1, 0.2}, kDegreesTo7);
}

TEST_CASE("aspheric elements converge to the exact surface like s^(order)", "[optics][elements][convergence]") {
  const std::vector<double> a = {2e-6, -3e-9};
  check_convergence(
      "refract_aspheric(50, -0.7, {2e-6, -3e-9}, 1, 1.5)",
      [&](int d) { return refract_aspheric(50, -0.7, a, 1, 1.5, d); },
      tracer_reference(make_surface(50, Profile::rotational, false, 1.5, -0.7, a)), {10, -6, 0.12, 0.1}, kDegreesTo7);
  check_convergence(
      "refract_aspheric(-40, 0.5, {-1e-6}, 1.6, 1)",
      [](int d) { return refract_aspheric(-40, 0.5, {-1e-6}, 1.6, 1, d); },
      transfer_reference(make_surface(-40, Profile::rotational, false, 1, 0.5, {-1e-6}), 1.6, 1), {-6, 5, 0.1, 0.1},
      kDegrees);
  check_convergence(
      "reflect_aspheric(-100, -1, {5e-7})", [](int d) { return reflect_aspheric(-100, -1, {5e-7}, d); },
      tracer_reference(make_surface(-100, Profile::rotational, true, 1, -1, {5e-7})), {15, 10, 0.1, -0.12},
      kDegreesTo7);
  // A conic without A terms (the quadric intersection alone).
  check_convergence(
      "refract_aspheric(60, -2, {}, 1, 1.5)", [](int d) { return refract_aspheric(60, -2, {}, 1, 1.5, d); },
      tracer_reference(make_surface(60, Profile::rotational, false, 1.5, -2)), {10, 8, 0.1, -0.15}, kDegrees);
}

TEST_CASE("an asphere with k = 0 and no asphericity is the sphere", "[optics][elements]") {
  for (int degree : {1, 3, 5, 9}) {
    CAPTURE(degree);
    const System44d sphere = refract_spherical(50, 1, 1.5, degree);
    CHECK(max_coefficient_diff(refract_aspheric(50, 0, {}, 1, 1.5, degree), sphere) == 0.0);
    // With zero A terms the intersection goes through Newton's method; same result to round-off.
    const double diff = max_coefficient_diff(refract_aspheric(50, 0, {0.0, 0.0}, 1, 1.5, degree), sphere);
    CAPTURE(diff);
    CHECK(diff < 1e-12);
    const double mirror_diff =
        max_coefficient_diff(reflect_aspheric(-70, 0, {0.0}, degree), reflect_spherical(-70, degree));
    CAPTURE(mirror_diff);
    CHECK(mirror_diff < 1e-12);
    // A paraboloid through both paths.
    const double conic_diff = max_coefficient_diff(refract_aspheric(40, -1, {0.0}, 1, 1.6, degree),
                                                   refract_aspheric(40, -1, {}, 1, 1.6, degree));
    CAPTURE(conic_diff);
    CHECK(conic_diff < 1e-12);
  }
}

TEST_CASE("elements that do nothing: equal indices, a stop, zero distance", "[optics][elements]") {
  const auto identity_error = [](const System44d& s) {
    const System44d id = System44d::identity(s.degree());
    return max_coefficient_diff(s, id);
  };
  for (int degree : {1, 5, 9}) {
    CAPTURE(degree);
    CHECK(identity_error(refract_spherical(50, 1.5, 1.5, degree)) < 1e-15);
    CHECK(identity_error(refract_cylindrical_x(-30, 1.7, 1.7, degree)) < 1e-15);
    CHECK(identity_error(refract_aspheric(40, -1, {1e-5}, 1.3, 1.3, degree)) < 1e-15);
    CHECK(identity_error(propagate(0.0, degree)) == 0.0);
    Surface stop = make_surface(30);  // a stop is a plane whatever its radius
    stop.stop = true;
    CHECK(identity_error(surface_element(stop, 1, 1, degree)) == 0.0);
    // A flat mirror reverses the direction of travel and nothing else: (x, y, dx, dy) unchanged.
    CHECK(identity_error(reflect_spherical(0, degree)) < 1e-15);
  }
}

TEST_CASE("refract_cylindrical_x is flat in the y-z section and the sphere in the x-z section", "[optics][elements]") {
  const int degree = 7;
  const double R = 40, n1 = 1.0, n2 = 1.6, eta = n1 / n2;
  const System44d cyl = refract_cylindrical_x(R, n1, n2, degree);
  const System44d sphere = refract_spherical(R, n1, n2, degree);
  const System44d flat = refract_spherical(0, n1, n2, degree);  // R = 0: a plane
  const auto& idx = MonomialIndex::get(4, degree);
  // dy' = eta dy for every ray: the normal has no y component.
  double dy_error = 0;
  for (std::size_t i = 0; i < cyl[3].size(); ++i) {
    const bool is_dy = idx.degree_of(i) == 1 && idx.exponents(i)[3] == 1;
    dy_error = std::max(dy_error, std::abs(cyl[3][i] - (is_dy ? eta : 0.0)));
  }
  CAPTURE(dy_error);
  CHECK(dy_error < 1e-15);
  // The flat refraction: x' = x, y' = y, dx' = eta dx, dy' = eta dy.
  CHECK(flat[0].num_terms() == 1);
  CHECK(flat[2].coefficient({0, 0, 1, 0}) == Approx(eta).epsilon(1e-15));
  double x_section = 0, y_section = 0;
  for (std::size_t i = 0; i < cyl[0].size(); ++i) {
    const std::uint8_t* e = idx.exponents(i);
    const bool in_xz = e[1] == 0 && e[3] == 0;  // monomials of x, dx only
    const bool in_yz = e[0] == 0 && e[2] == 0;  // monomials of y, dy only
    for (int k = 0; k < 4; ++k) {
      if (in_xz && (k == 0 || k == 2)) x_section = std::max(x_section, std::abs(cyl[k][i] - sphere[k][i]));
      if (in_yz) y_section = std::max(y_section, std::abs(cyl[k][i] - flat[k][i]));
    }
  }
  CAPTURE(x_section, y_section);
  CHECK(x_section < 1e-12);
  CHECK(y_section < 1e-15);
  // The same as rays: in the x-z plane the cylinder is the sphere, in the y-z plane a plane.
  for (double s : {0.2, 0.5, 1.0}) {
    CAPTURE(s);
    const Ray xz = {8 * s, 0, 0.15 * s, 0}, yz = {0, 8 * s, 0, 0.15 * s};
    const Ray cx = evaluate(cyl, xz), sx = evaluate(sphere, xz);
    CHECK(std::abs(cx[0] - sx[0]) < 1e-12);
    CHECK(std::abs(cx[2] - sx[2]) < 1e-14);
    CHECK(cx[1] == 0.0);
    CHECK(cx[3] == 0.0);
    const Ray cy = evaluate(cyl, yz);
    CHECK(std::abs(cy[1] - yz[1]) < 1e-14);
    CHECK(std::abs(cy[3] - eta * yz[3]) < 1e-15);
    CHECK(cy[0] == 0.0);
    CHECK(cy[2] == 0.0);
  }
  // And refract_cylindrical_y is refract_cylindrical_x with x and y exchanged.
  const System44d cyl_y = refract_cylindrical_y(R, n1, n2, degree);
  const Ray r = {3, -5, 0.1, 0.07}, swapped = {-5, 3, 0.07, 0.1};
  const Ray a = evaluate(cyl_y, r), b = evaluate(cyl, swapped);
  CHECK(std::abs(a[0] - b[1]) < 1e-13);
  CHECK(std::abs(a[1] - b[0]) < 1e-13);
  CHECK(std::abs(a[2] - b[3]) < 1e-15);
  CHECK(std::abs(a[3] - b[2]) < 1e-15);
}

TEST_CASE("reflecting elements agree with the exact mirror", "[optics][elements]") {
  // Paraxially a mirror of radius R is a lens of focal length -R/2 that reverses the ray:
  // dx' = dx + 2 x / R (for R > 0 the mirror is convex to the incoming light and diverges).
  for (double R : {-80.0, 120.0}) {
    CAPTURE(R);
    const System44d m = reflect_spherical(R, 5);
    CHECK(m[2].coefficient({1, 0, 0, 0}) == Approx(2 / R).epsilon(1e-14));
    CHECK(m[2].coefficient({0, 0, 1, 0}) == Approx(1.0).epsilon(1e-14));
    CHECK(m[0].coefficient({1, 0, 0, 0}) == Approx(1.0).epsilon(1e-14));
    // Degree 15 on a modest ray is exact to round-off.
    const System44d high = reflect_spherical(R, 15);
    for (const Ray& r : std::vector<Ray>{{5, -3, 0.05, 0.08}, {-2, 6, -0.1, 0.02}}) {
      const double e = max_error(evaluate(high, r), exact_sphere(r, R, 1, 1, true));
      CAPTURE(r[0], r[1], r[2], r[3], e);
      CHECK(e < 1e-11);
    }
  }
  // The mirror reverses the direction of travel: after it the exact tracer moves toward -z.
  Lens lens;
  lens.surfaces = {make_surface(-100, Profile::rotational, true)};
  lens.surfaces[0].thickness = -50;
  RayIn in;
  in.x = 4;
  const TraceResult out = trace_exact(lens, in, TraceOptions{NAN, false, false});
  const System44d composed = reflect_spherical(-100, 9) >> propagate(-50, 9, -1.0);
  const Ray poly = evaluate(composed, {4, 0, 0, 0});
  CAPTURE(out.x, poly[0]);
  CHECK(std::abs(out.x - poly[0]) < 1e-8);
  CHECK(std::abs(out.dx - poly[2]) < 1e-10);
  // A concave mirror (R < 0 here) focuses parallel light at R/2 in front of it: x is near 0 there.
  const System44d to_focus = reflect_spherical(-100, 1) >> propagate(-50, 1, -1.0);
  CHECK(std::abs(to_focus[0].coefficient({1, 0, 0, 0})) < 1e-14);
}

namespace {

/// A test lens with every kind of element: an asphere, a cemented interface, a cylinder, a fold
/// by a mirror and thicknesses after it that are negative.
Lens mixed_lens(bool with_mirror) {
  Lens lens;
  lens.surfaces.push_back(make_surface(60, Profile::rotational, false, 1.62, -0.5, {1e-6}));
  lens.surfaces.back().thickness = 6;
  lens.surfaces.push_back(make_surface(-40, Profile::rotational, false, 1.75));
  lens.surfaces.back().thickness = 2;
  lens.surfaces.push_back(make_surface(-150, Profile::rotational, false, 1.0));
  lens.surfaces.back().thickness = 10;
  lens.surfaces.push_back(make_surface(200, Profile::cylindrical_x, false, 1.5));
  lens.surfaces.back().thickness = 4;
  lens.surfaces.push_back(make_surface(0, Profile::rotational, false, 1.0));
  lens.surfaces.back().thickness = 30;
  if (with_mirror) {
    lens.surfaces.push_back(make_surface(-300, Profile::rotational, true, 1.0));
    lens.surfaces.back().thickness = -40;
  }
  return lens;
}

/// The lens composed from elements, from the first vertex plane to `image_distance` after the
/// last vertex.
System44d compose_elements(const Lens& lens, double image_distance, int degree) {
  System44d s = System44d::identity(degree);
  double dir = 1;
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const Surface& surface = lens.surfaces[i];
    if (i > 0) s = s >> propagate(lens.surfaces[i - 1].thickness, degree, dir);
    const double n1 = lens.medium_before(i).get_index(550), n2 = surface.material.get_index(550);
    s = s >> surface_element(surface, n1, n2, degree);
    if (surface.reflect) dir = -dir;
  }
  return s >> propagate(image_distance, degree, dir);
}

System44d trace_polynomial(const Lens& lens, double image_distance, int degree) {
  PlaneRay<Poly4d> ray{Poly4d::variable(0, degree), Poly4d::variable(1, degree), Poly4d::variable(2, degree),
                       Poly4d::variable(3, degree), 1.0};
  auto index = [](const OpticalMaterial& m) { return Poly4d(m.get_index(550)); };
  auto no_rims = [](std::size_t, const auto&...) { return BlockReason::none; };
  Poly4d transmittance;
  int at = -1;
  const BlockReason b = trace_lens(lens, ray, index, image_distance, no_rims, transmittance, at);
  REQUIRE(b == BlockReason::none);
  System44d s;
  s[0] = ray.x;
  s[1] = ray.y;
  s[2] = ray.dx;
  s[3] = ray.dy;
  return s;
}

}  // namespace

TEST_CASE("composing elements equals tracing the whole lens polynomially", "[optics][elements][compose]") {
  for (bool mirror : {false, true}) {
    for (int degree : {3, 5, 7}) {
      CAPTURE(mirror, degree);
      const Lens lens = mixed_lens(mirror);
      const double image = mirror ? -25.0 : 45.0;
      const System44d composed = compose_elements(lens, image, degree);
      const System44d traced = trace_polynomial(lens, image, degree);
      double scale = 0;
      for (int k = 0; k < 4; ++k)
        for (std::size_t i = 0; i < traced[k].size(); ++i) scale = std::max(scale, std::abs(traced[k][i]));
      const double diff = max_coefficient_diff(composed, traced);
      CAPTURE(diff, scale);
      CHECK(diff < 1e-12 * std::max(1.0, scale));
    }
  }
}

TEST_CASE("a composed multi-surface lens converges to trace_exact like s^(order)", "[optics][elements][convergence]") {
  for (bool mirror : {false, true}) {
    const Lens lens = mixed_lens(mirror);
    const double image = mirror ? -25.0 : 45.0;
    const Reference exact = [&lens, image](const Ray& r) {
      RayIn in;
      in.x = r[0];
      in.y = r[1];
      in.dx = r[2];
      in.dy = r[3];
      const TraceResult out = trace_exact(lens, in, TraceOptions{image, false, false});
      return Ray{out.x, out.y, out.dx, out.dy};
    };
    check_convergence(mirror ? "mixed lens with a mirror" : "mixed lens",
                      [&](int d) { return compose_elements(lens, image, d); }, exact, {4, -3, 0.04, 0.05},
                      {1, 3, 5, 7});
  }
}

TEST_CASE("the supplement's _5 elements are the double elements at degree 5 cast to float", "[optics][elements]") {
  // Values that floats represent exactly, so both sides see the same numbers.
  const float R = 48.5f, n1 = 1.0f, n2 = 1.515625f, t = 12.25f;
  CHECK(propagate_5(t) == propagate(t, 5).cast<float>());
  CHECK(two_plane_5(t) == two_plane(static_cast<double>(t), 5).cast<float>());
  CHECK(two_plane(t) == two_plane_5(t));
  CHECK(refract_spherical_5(R, n1, n2) == refract_spherical(R, n1, n2, 5).cast<float>());
  CHECK(refract_spherical_5(-R, n2, n1) == refract_spherical(-R, n2, n1, 5).cast<float>());
  CHECK(reflect_spherical_5(R) == reflect_spherical(R, 5).cast<float>());
  CHECK(refract_cylindrical_x_5(R, n1, n2) == refract_cylindrical_x(R, n1, n2, 5).cast<float>());
  CHECK(refract_cylindrical_y_5(R, n1, n2) == refract_cylindrical_y(R, n1, n2, 5).cast<float>());
  CHECK(reflect_cylindrical_x_5(R) == reflect_cylindrical_x(R, 5).cast<float>());
  CHECK(reflect_cylindrical_y_5(R) == reflect_cylindrical_y(R, 5).cast<float>());
  const System44f s = refract_spherical_5(R, n1, n2);
  for (int k = 0; k < 4; ++k) CHECK(s[k].degree() == 5);
}
