// Tests of first-order optics (src/optics/paraxial.h) against a y-nu trace written here, the
// lensmaker and Newton equations, and the focus and magnification of two-plane systems.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "optics/elements.h"
#include "optics/material.h"
#include "optics/paraxial.h"
#include "optics/surface.h"
#include "poly/composition.h"

using namespace polyopt;

namespace {

/// One surface of a hand-made paraxial section: curvature, index after, distance to the next.
struct HandSurface {
  double c, n, t;
};

struct HandData {
  double efl, bfl, ffl;
};

/// Paraxial (y, nu = n u) trace of a ray parallel to the axis at height 1, from air to air.
/// Refraction: nu' = nu - y c (n' - n); transfer: y' = y + t nu' / n'.
void trace_parallel(const std::vector<HandSurface>& s, double& y, double& u) {
  y = 1;
  double nu = 0, n = 1;
  for (std::size_t i = 0; i < s.size(); ++i) {
    nu -= y * s[i].c * (s[i].n - n);
    n = s[i].n;
    if (i + 1 < s.size()) y += s[i].t * nu / n;
  }
  u = nu / n;
}

/// The same lens seen from the other side: surfaces in reverse order, curvatures negated.
std::vector<HandSurface> reversed(const std::vector<HandSurface>& s) {
  std::vector<HandSurface> r;
  for (std::size_t j = s.size(); j-- > 0;) {
    const double n_before = j == 0 ? 1.0 : s[j - 1].n;
    const double t_before = j == 0 ? 0.0 : s[j - 1].t;
    r.push_back({-s[j].c, n_before, t_before});
  }
  return r;
}

HandData hand_paraxial(const std::vector<HandSurface>& s) {
  double y, u;
  trace_parallel(s, y, u);
  HandData d;
  d.efl = -1.0 / u;
  d.bfl = -y / u;
  double yr, ur;
  trace_parallel(reversed(s), yr, ur);
  d.ffl = yr / ur;  // minus the reversed lens's bfl: the front focal point lies before the lens
  return d;
}

/// Image distance and magnification of an axial object `s` before the first vertex, by a
/// y-nu trace of the ray from the object point: m = u_object / u_image (air on both sides).
void hand_finite(const std::vector<HandSurface>& s, double object_distance, double& image, double& m) {
  double u0 = 0.01, y = object_distance * u0, nu = u0, n = 1;
  for (std::size_t i = 0; i < s.size(); ++i) {
    nu -= y * s[i].c * (s[i].n - n);
    n = s[i].n;
    if (i + 1 < s.size()) y += s[i].t * nu / n;
  }
  image = -y / nu;
  m = u0 / nu;
}

Surface surface(double radius, double n, double thickness, Profile profile = Profile::rotational) {
  Surface s;
  s.radius = radius;
  s.thickness = thickness;
  s.semi_diameter = 20;
  s.profile = profile;
  s.material = OpticalMaterial::constant(n);
  return s;
}

Lens lens_of(const std::vector<Surface>& surfaces) {
  Lens lens;
  lens.surfaces = surfaces;
  lens.object_at_infinity = true;
  return lens;
}

/// The hand section of a lens: curvature along x (or y) for cylinders.
std::vector<HandSurface> hand_section(const Lens& lens, bool x_section) {
  std::vector<HandSurface> s;
  for (const Surface& surf : lens.surfaces) {
    const bool flat =
        (x_section && surf.profile == Profile::cylindrical_y) || (!x_section && surf.profile == Profile::cylindrical_x);
    s.push_back({flat ? 0.0 : surf.curvature(), surf.material.get_index(550), surf.thickness});
  }
  return s;
}

// Classic prescriptions with constant indices (nd of the glasses).
Lens singlet() { return lens_of({surface(50, 1.5168, 5), surface(-50, 1, 45)}); }
Lens cemented_doublet() {
  // A crown-flint cemented achromat of about 93 mm focal length.
  return lens_of({surface(61.07, 1.5168, 6), surface(-44.53, 1.6200, 2.5), surface(-129.92, 1, 95)});
}
Lens cooke_triplet() {
  // A Cooke triplet of about 50 mm focal length (positive crowns around a negative flint).
  return lens_of({surface(21.48, 1.6204, 2.0), surface(-124.1, 1, 5.26), surface(-19.1, 1.6209, 1.25),
                  surface(22.0, 1, 4.69), surface(328.9, 1.6204, 2.25), surface(-16.7, 1, 43)});
}

void check_close(double got, double expected, double rel) {
  CAPTURE(got, expected);
  CHECK(std::abs(got - expected) <= rel * std::abs(expected));
}

/// The lens from its first vertex plane to its last, composed from elements at `degree`.
System44d compose(const Lens& lens, int degree) {
  System44d s = System44d::identity(degree);
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    if (i > 0) s = s >> propagate(lens.surfaces[i - 1].thickness, degree);
    s = s >> surface_element(lens.surfaces[i], lens.medium_before(i).get_index(550),
                             lens.surfaces[i].material.get_index(550), degree);
  }
  return s;
}

}  // namespace

TEST_CASE("EFL, BFL and FFL of classic lenses match a hand y-nu trace", "[optics][paraxial]") {
  struct Case {
    const char* name;
    Lens lens;
  };
  for (const Case& c : {Case{"singlet", singlet()}, Case{"cemented doublet", cemented_doublet()},
                        Case{"Cooke triplet", cooke_triplet()}}) {
    CAPTURE(c.name);
    const ParaxialData p = paraxial(c.lens, 550);
    const HandData h = hand_paraxial(hand_section(c.lens, true));
    CAPTURE(p.x.efl, h.efl, p.x.bfl, h.bfl);
    check_close(p.x.efl, h.efl, 1e-9);
    check_close(p.x.bfl, h.bfl, 1e-9);
    check_close(p.x.ffl, h.ffl, 1e-9);
    // Rotational lenses: both sections agree.
    check_close(p.y.efl, p.x.efl, 1e-12);
    check_close(p.y.bfl, p.x.bfl, 1e-12);
    // Object at infinity: the image is at the back focal point, magnification 0.
    check_close(p.x.image_distance, p.x.bfl, 1e-12);
    CHECK(p.x.magnification == 0.0);
    // The principal planes: the focal points lie one focal length from them.
    check_close(p.x.bfl - p.x.back_principal, p.x.efl, 1e-9);
    check_close(p.x.front_principal - p.x.efl, p.x.ffl, 1e-9);
    // A transfer matrix between media of index 1 has determinant 1.
    const TransferMatrix& m = p.x.matrix;
    CHECK(std::abs(m.A * m.D - m.B * m.C - 1.0) < 1e-12);
  }
  // The prescriptions are what they say they are.
  CHECK(paraxial(cemented_doublet(), 550).x.efl == Approx(92.7).epsilon(0.01));
  CHECK(paraxial(cooke_triplet(), 550).x.efl == Approx(50).epsilon(0.1));
}

TEST_CASE("a thick singlet follows the lensmaker formula, a thin one its thin-lens limit", "[optics][paraxial]") {
  const double n = 1.5168;
  for (double t : {0.0, 1e-4, 5.0, 20.0}) {
    for (const auto& radii : std::vector<std::pair<double, double>>{{50, -50}, {30, 200}, {-80, -25}, {40, 0}}) {
      const double R1 = radii.first, R2 = radii.second;
      CAPTURE(t, R1, R2);
      const double c1 = 1 / R1, c2 = R2 == 0 ? 0 : 1 / R2;
      const double power = (n - 1) * (c1 - c2 + (n - 1) * t * c1 * c2 / n);
      const double f = 1 / power;
      const ParaxialData p = paraxial(lens_of({surface(R1, n, t), surface(R2, 1, 50)}), 550);
      check_close(p.x.efl, f, 1e-12);
      // Principal planes of a thick lens: h1 = -f (n-1) t / (n R2), h2 = -f (n-1) t / (n R1).
      const double h1 = -f * (n - 1) * t * c2 / n, h2 = -f * (n - 1) * t * c1 / n;
      CAPTURE(p.x.front_principal, h1, p.x.back_principal, h2);
      CHECK(std::abs(p.x.front_principal - h1) < 1e-9);
      CHECK(std::abs(p.x.back_principal - h2) < 1e-9);
      if (t == 0.0) check_close(p.x.efl, 1 / ((n - 1) * (c1 - c2)), 1e-12);
    }
  }
}

TEST_CASE("a finite object: image distance and magnification follow Newton's equation", "[optics][paraxial]") {
  for (double s : {150.0, 300.0, 1000.0, 20.0}) {
    for (const Lens& base : {singlet(), cemented_doublet(), cooke_triplet()}) {
      Lens lens = base;
      lens.object_at_infinity = false;
      lens.object_distance_mm = s;
      const ParaxialData p = paraxial(lens, 550);
      // Newton: x_o x_i = -f^2, m = -x_i / f, with x_o from the front focal point to the object
      // and x_i from the back focal point to the image.
      const double f = p.x.efl, x_o = -s - p.x.ffl, x_i = -f * f / x_o;
      CAPTURE(s, f, x_o, x_i, p.x.image_distance, p.x.magnification);
      check_close(p.x.image_distance, p.x.bfl + x_i, 1e-9);
      check_close(p.x.magnification, -x_i / f, 1e-9);
      check_close(p.x.magnification, f / x_o, 1e-9);
      double image, m;
      hand_finite(hand_section(lens, true), s, image, m);
      check_close(p.x.image_distance, image, 1e-9);
      check_close(p.x.magnification, m, 1e-9);
      check_close(p.y.magnification, p.x.magnification, 1e-12);
    }
  }
}

TEST_CASE("anamorphic lenses: a cylinder acts in one section only", "[optics][paraxial]") {
  SECTION("a plano-convex cylinder: finite EFL in x, none in y") {
    const Lens lens = lens_of({surface(50, 1.5, 5, Profile::cylindrical_x), surface(0, 1, 95)});
    const ParaxialData p = paraxial(lens, 550);
    check_close(p.x.efl, 100, 1e-12);  // R / (n - 1), whatever the thickness
    CHECK(p.y.matrix.C == 0.0);
    CHECK(std::isinf(p.y.efl));
    CHECK(std::isinf(p.y.bfl));
    const ParaxialData q = paraxial(lens_of({surface(50, 1.5, 5, Profile::cylindrical_y), surface(0, 1, 95)}), 550);
    check_close(q.y.efl, 100, 1e-12);
    CHECK(std::isinf(q.x.efl));
  }
  SECTION("a singlet and a cylinder: the y section is the singlet's") {
    Lens lens = singlet();
    lens.surfaces.back().thickness = 3;
    lens.surfaces.push_back(surface(200, 1.5, 3, Profile::cylindrical_x));
    lens.surfaces.push_back(surface(0, 1, 40));
    const ParaxialData p = paraxial(lens, 550);
    const HandData hx = hand_paraxial(hand_section(lens, true)), hy = hand_paraxial(hand_section(lens, false));
    check_close(p.x.efl, hx.efl, 1e-9);
    check_close(p.x.bfl, hx.bfl, 1e-9);
    check_close(p.y.efl, hy.efl, 1e-9);
    check_close(p.y.bfl, hy.bfl, 1e-9);
    // The cylinder's flat section: the same as the singlet followed by a plane-parallel plate.
    Lens plate = lens;
    plate.surfaces[2].profile = Profile::rotational;
    plate.surfaces[2].radius = 0;
    const ParaxialData pp = paraxial(plate, 550);
    check_close(p.y.efl, pp.y.efl, 1e-12);
    check_close(p.y.bfl, pp.y.bfl, 1e-12);
    check_close(p.y.efl, paraxial(singlet(), 550).y.efl, 1e-12);  // a plate does not change the EFL
    CHECK(p.x.efl < p.y.efl);
  }
}

TEST_CASE("a spherical mirror: focal length -R/2 and the mirror equation", "[optics][paraxial][mirror]") {
  for (double R : {-100.0, -250.0, 80.0}) {
    CAPTURE(R);
    Surface mirror = surface(R, 1, -60);
    mirror.reflect = true;
    Lens lens = lens_of({mirror});
    const ParaxialData p = paraxial(lens, 550);
    // Concave toward the light (R < 0) converges: f = -R/2 > 0, the focus R/2 before the vertex.
    check_close(p.x.efl, -R / 2, 1e-12);
    check_close(p.x.bfl, R / 2, 1e-12);
    check_close(p.y.efl, -R / 2, 1e-12);
    // A real object s before the mirror: 1/s + 1/s' = -2/R, the image s' before it (z = -s').
    lens.object_at_infinity = false;
    lens.object_distance_mm = 300;
    const ParaxialData q = paraxial(lens, 550);
    const double s_image = 1 / (-2 / R - 1 / 300.0);
    check_close(q.x.image_distance, -s_image, 1e-12);
    check_close(q.x.magnification, -s_image / 300.0, 1e-12);
  }
}

TEST_CASE("entrance pupil and f-number", "[optics][paraxial]") {
  SECTION("a stop before the lens is its own entrance pupil") {
    Surface stop = surface(0, 1, 2);
    stop.stop = true;
    stop.semi_diameter = 10;
    Lens lens = singlet();
    lens.surfaces.insert(lens.surfaces.begin(), stop);
    const ParaxialData p = paraxial(lens, 550);
    CHECK(p.x.entrance_pupil == Approx(0).margin(1e-12));
    check_close(p.x.entrance_pupil_semi_diameter, 10, 1e-12);
    check_close(p.x.f_number, p.x.efl / 20, 1e-12);
    check_close(p.x.efl, paraxial(singlet(), 550).x.efl, 1e-12);
  }
  SECTION("a stop behind the lens is seen through it") {
    Lens lens = singlet();
    lens.surfaces.back().thickness = 10;
    Surface stop = surface(0, 1, 30);
    stop.stop = true;
    stop.semi_diameter = 5;
    lens.surfaces.push_back(stop);
    // Heights at the stop of the rays (y, u) = (1, 0) and (0, 1) at the first vertex: the stop's
    // A and B; the entrance pupil is where the chief ray, aimed at the stop's centre, crosses the axis.
    const auto hand = hand_section(lens, true);
    double A, u;
    trace_parallel(hand, A, u);
    double y = 0, nu = 1, n = 1;
    for (std::size_t i = 0; i < hand.size(); ++i) {
      nu -= y * hand[i].c * (hand[i].n - n);
      n = hand[i].n;
      if (i + 1 < hand.size()) y += hand[i].t * nu / n;
    }
    const double B = y;
    const ParaxialData p = paraxial(lens, 550);
    check_close(p.x.entrance_pupil, B / A, 1e-9);
    check_close(p.x.entrance_pupil_semi_diameter, 5 / std::abs(A), 1e-9);
    check_close(p.x.f_number, p.x.efl / (2 * 5 / std::abs(A)), 1e-9);
  }
}

TEST_CASE("find_focus and get_magnification on two-plane systems", "[optics][paraxial][focus]") {
  const double dist0 = 300;
  for (int degree : {1, 3, 5}) {
    for (const Lens& base : {singlet(), cemented_doublet(), cooke_triplet()}) {
      CAPTURE(degree);
      Lens lens = base;
      lens.object_at_infinity = false;
      lens.object_distance_mm = dist0;
      const ParaxialData p = paraxial(lens, 550);
      System44d system = two_plane(dist0, degree) >> compose(lens, degree);
      const double fx = find_focus_X(system), fy = find_focus_Y(system);
      CAPTURE(fx, fy, p.x.image_distance);
      check_close(fx, p.x.image_distance, 1e-9);
      check_close(fy, p.y.image_distance, 1e-9);
      system = system >> propagate(fx, degree);
      check_close(get_magnification_X(system), p.x.magnification, 1e-9);
      check_close(get_magnification_Y(system), p.y.magnification, 1e-9);
      // At the focus the image does not depend on the pupil point, to first order.
      CHECK(std::abs(linear_coefficient(system, 0, 2)) < 1e-9);
      CHECK(std::abs(linear_coefficient(system, 1, 3)) < 1e-9);
    }
  }
  SECTION("anamorphic: each section has its own focus") {
    Lens lens = singlet();
    lens.surfaces.back().thickness = 3;
    lens.surfaces.push_back(surface(200, 1.5, 3, Profile::cylindrical_x));
    lens.surfaces.push_back(surface(0, 1, 40));
    lens.object_at_infinity = false;
    lens.object_distance_mm = dist0;
    const ParaxialData p = paraxial(lens, 550);
    System44d system = two_plane(dist0, 3) >> compose(lens, 3);
    const double fx = find_focus_X(system), fy = find_focus_Y(system);
    CAPTURE(fx, fy);
    check_close(fx, p.x.image_distance, 1e-9);
    check_close(fy, p.y.image_distance, 1e-9);
    CHECK(fx < fy - 1.0);
    const System44d at_x = system >> propagate(fx, 3), at_y = system >> propagate(fy, 3);
    check_close(get_magnification_X(at_x), p.x.magnification, 1e-9);
    check_close(get_magnification_Y(at_y), p.y.magnification, 1e-9);
    // Newton's equation in each section.
    for (const SectionData* d : {&p.x, &p.y}) {
      const double x_o = -dist0 - d->ffl, x_i = -d->efl * d->efl / x_o;
      check_close(d->image_distance, d->bfl + x_i, 1e-9);
      check_close(d->magnification, d->efl / x_o, 1e-9);
    }
  }
  SECTION("float systems, as in the supplement") {
    const System44f system = two_plane(static_cast<float>(dist0)) >> compose(singlet(), 5).cast<float>();
    Lens lens = singlet();
    lens.object_at_infinity = false;
    lens.object_distance_mm = dist0;
    const ParaxialData p = paraxial(lens, 550);
    const float f = find_focus_X(system);
    CHECK(f == Approx(p.x.image_distance).epsilon(1e-5));
    const System44f at_focus = system >> propagate_5(f);
    CHECK(get_magnification_X(at_focus) == Approx(p.x.magnification).epsilon(1e-4));
  }
}
