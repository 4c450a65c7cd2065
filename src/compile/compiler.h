// The compile pipeline: a prescription becomes the polynomial systems a renderer evaluates.
//
//  - main: (x, y, dx, dy[, lambda - lambda0]) on the plane z = 0 through the first vertex ->
//    (x, y, dx, dy) on the image plane (with reverse: from the image plane to the first vertex
//    plane, see docs/conventions.md);
//  - modulation: M_F of the supplement's equation (6), the product of the Fresnel (or coated)
//    transmittances and the glasses' internal transmittances (docs/transmittance.md), times the
//    Lambertian cosine at the image plane with lambert;
//  - apertures: for every rim and the stop, the ray's position where it meets that surface, so
//    each ray is tested per aperture at evaluation time (the supplement's M_1 and M_4); a central
//    obscuration is a second, inner test on the same position polynomials.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "compile/ray_set.h"
#include "compile/sparse_poly.h"
#include "compile/symmetric_form.h"
#include "optics/ghost.h"
#include "optics/paraxial.h"
#include "optics/surface.h"
#include "optics/tracer.h"

namespace polyopt {

enum class FitVariables { pupil_angle, ray };

struct CompileOptions {
  int degree = 5;              ///< 1..15
  bool spectral = false;       ///< wavelength as fifth input variable
  bool reverse = false;        ///< image -> object
  double wavelength_nm = NAN;  ///< lambda0; NaN = the prescription's
  bool focus_auto = false;     ///< image plane at the paraxial focus for the object distance
  bool lambert = false;        ///< multiply the modulation by the cosine at the image plane
  /// Keep only the apertures that are the first to block some ray of the lens's field (rays
  /// over the whole first surface, in the directions of the field the sensor covers), so a
  /// kernel tests the few rims that vignette instead of all of them. See aperture_pruning.h.
  bool prune_apertures = false;
  /// Degree of the aperture polynomials (0 = the degree): a rim test needs far less accuracy
  /// than the image, and these polynomials are most of a kernel's work.
  int aperture_degree = 0;
  /// Drop the terms whose largest contribution over the standard rays is below this many
  /// micrometres (0 = keep all). See prune_terms() in aperture_pruning.h.
  double prune_um = 0;
  /// Fit every polynomial by least squares to rays traced through the exact tracer over the
  /// lens's field and pupil, instead of expanding it about the axis (compile/fit.h).
  bool fit = false;
  int max_terms = 0;       ///< fit: basis functions per output, chosen greedily (0 = all of the basis)
  int train_rays = 20000;  ///< fit: rays that pass the lens to train on
  std::uint64_t seed = 1;  ///< fit: the training rays' random seed (same seed, same blob)
  /// fit: the variables of a forward fit (InputVariables); `ray` keeps the first-vertex ray, for
  /// comparison.
  FitVariables fit_variables = FitVariables::pupil_angle;
  /// fit: the plane of the pupil variable, mm after the first vertex (NaN = where the real chief
  /// rays cross nearest the axis). The fit's error depends on it: the 180-degree fisheye leaves
  /// 2.5 um RMS over 0-80 % of its field on the chief rays' plane (6.7 mm) and 0.6 um at 9 mm.
  double fit_pupil_mm = NAN;
  /// fit: how far the pupil variable is stretched toward the rim of its domain, in [0, 1)
  /// (InputVariables::rim_stretch; 0 = not at all), or NaN: a forward fit in the pupil variables
  /// tries none and 0.4 and keeps 0.4 where its training RMS is smaller by a quarter (the
  /// stretch costs the rim tests and the stop's position some accuracy). A lens whose ray map
  /// bends sharply just past the rim of its pupil wants it: the f/1.2 Nikkor, whose marginal rays
  /// graze total internal reflection at surface 6, leaves 1.98 um RMS over 0-80 % of its field at
  /// degree 11 without and 0.80 um with 0.4.
  double fit_rim_stretch = NAN;
};

/// The inputs a polynomial system was made for: per variable (x, y, dx, dy, lambda - lambda0),
/// the range of the training rays of a fit.
struct InputDomain {
  bool fitted = false;  ///< false: Taylor expansion, no box
  std::array<double, 5> lo{}, hi{};
  /// Whether the input variables `v` (num_vars of them) lie in the box.
  bool contains(const double* v, int num_vars) const {
    if (!fitted) return true;
    for (int i = 0; i < num_vars; ++i)
      if (!(v[i] >= lo[i] && v[i] <= hi[i])) return false;
    return true;
  }
  /// "x in [-12.5, 12.5], y in [...], ..." for the first num_vars variables.
  std::string describe(int num_vars) const;
};

/// The variables a system's polynomials are functions of. A Taylor expansion uses the ray itself,
/// (x, y, dx, dy) on the first-vertex plane. A forward fit uses the ray's crossing with the plane
/// of the real entrance pupil and its direction scaled to its angle from the axis:
///   x~ = x + z dx / dz,  y~ = y + z dy / dz,  (dx~, dy~) = (dx, dy) asin(s) / s,  s = |(dx, dy)|,
/// with z the pupil's distance after the first vertex (the plane the chief rays cross nearest the
/// axis, compile/fit.cpp). On a wide-angle lens the first-vertex
/// position of the rays through the stop moves with the field far more than their pupil position,
/// and a fisheye's image height goes with the angle, not its sine: in these variables the ray map
/// is much closer to a polynomial (docs/fitting.md has the measurements).
///
/// A fit may also stretch the pupil position toward the rim of its domain (radius a): with
/// q = |(x~, y~)|^2 / a^2 the position is scaled to the squared radius t a^2, t the root of
///   q = (1 + b) t - b t^2   (t = 2 q / (1 + b + sqrt((1 + b)^2 - 4 b q))),
/// so that t runs 1 / (1 - b) times as fast as q at the rim. Where the ray map has a branch point
/// just past the rim of the pupil (a marginal ray grazing total internal reflection), a
/// polynomial's error piles up at the rim; in t the branch point lies farther from the domain,
/// in the sense that matters to polynomial approximation, and the same degree reaches it. Past
/// q = (1 + b)^2 / (4 b), beyond the domain, t stays at its last value (the square root's argument
/// is clamped at 0), so no ray gives a NaN.
///
/// All of these are rotationally symmetric and keep the parities of the mirror planes, so the
/// symmetric form and the parity basis hold in them unchanged. Stored in the blob; every evaluator
/// applies them first.
struct InputVariables {
  bool pupil_angle = false;  ///< false: the ray itself
  double pupil_mm = 0;       ///< z, the plane of the positions after the first vertex
  double rim_stretch = 0;    ///< b in [0, 1): 0, no stretch
  double rim_mm = 0;         ///< a, the radius of the domain of (x~, y~) the stretch ends at
  bool stretched() const { return rim_stretch > 0; }
  /// The factor (x~, y~) is scaled by, of q = |(x~, y~)|^2 / a^2.
  double stretch_factor(double q) const {
    const double b1 = 1 + rim_stretch, d = std::max(b1 * b1 - 4 * rim_stretch * q, 0.0);
    return std::sqrt(2 / (b1 + std::sqrt(d)));
  }
  /// Its inverse's, of t = |(x', y')|^2 / a^2, the stretched position's.
  double unstretch_factor(double t) const { return std::sqrt(std::max(1 + rim_stretch - rim_stretch * t, 0.0)); }
  /// The stretch alone, in place on (x~, y~).
  void stretch(double v[2]) const {
    if (!stretched()) return;
    const double k = stretch_factor((v[0] * v[0] + v[1] * v[1]) / (rim_mm * rim_mm));
    v[0] *= k;
    v[1] *= k;
  }
  /// (x, y, dx, dy) -> (x~, y~, dx~, dy~), in place; the ray must have dx^2 + dy^2 < 1.
  void apply(double v[4]) const {
    if (pupil_angle) {
      const double s2 = v[2] * v[2] + v[3] * v[3], s = std::sqrt(s2), dz = std::sqrt(1 - s2);
      v[0] += pupil_mm * v[2] / dz;
      v[1] += pupil_mm * v[3] / dz;
      // asin(s)/s, by its series where the quotient loses digits.
      const double g = s > 1e-4 ? std::asin(s) / s : 1 + s2 / 6;
      v[2] *= g;
      v[3] *= g;
    }
    stretch(v);
  }
  /// The inverse of apply: the fit's variables -> the ray (x, y, dx, dy); angles below pi/2.
  void to_ray(double v[4]) const {
    if (stretched()) {
      const double k = unstretch_factor((v[0] * v[0] + v[1] * v[1]) / (rim_mm * rim_mm));
      v[0] *= k;
      v[1] *= k;
    }
    if (!pupil_angle) return;
    const double theta = std::hypot(v[2], v[3]);
    const double g = theta > 1e-4 ? std::sin(theta) / theta : 1 - theta * theta / 6;
    v[2] *= g;
    v[3] *= g;
    const double dz = std::sqrt(1 - v[2] * v[2] - v[3] * v[3]);
    v[0] -= pupil_mm * v[2] / dz;
    v[1] -= pupil_mm * v[3] / dz;
  }
};

/// What a fit did (compile/fit.h): its training error and cost.
struct FitSummary {
  std::size_t train_rays = 0;   ///< rays that pass the lens, trained on
  std::size_t traced_rays = 0;  ///< all rays traced (blocked ones train the aperture tests)
  double train_rms_um = NAN;    ///< RMS image-plane error on the training rays
  double seconds = 0;           ///< tracing and solving
  bool symmetric = false;       ///< fitted in the rotationally symmetric form
};

/// One aperture test: the ray's position (x, y) on a surface, r^2 = x^2 + y^2, passes when
/// obscuration^2 <= r^2 <= radius^2 (the outer test is the rim, the inner one the central
/// obscuration, tested only where there is one; NaN fails).
struct Aperture {
  int surface = 0;         ///< index in the prescription (the traced order: reversed with reverse)
  bool stop = false;       ///< the aperture stop, otherwise a rim
  double radius = 0;       ///< mm
  double obscuration = 0;  ///< mm, radius of the central opaque disc; 0 = none
  SparsePoly x, y;         ///< position on the surface as functions of the input ray
  /// Whether a ray at squared radius `r2` on the surface passes this aperture.
  bool passes(double r2) const {
    return r2 <= radius * radius && (obscuration == 0 || r2 >= obscuration * obscuration);
  }
};

struct CompiledGhost;

struct CompiledLens {
  std::string name;
  int num_vars = 4;  ///< 4, or 5 with the wavelength
  int degree = 5;
  double wavelength_nm = 550;  ///< lambda0: the fifth variable is lambda - lambda0 (nm)
  bool reverse = false;
  bool lambert = false;
  double image_distance_mm = 0;    ///< last vertex to the image plane used
  std::array<SparsePoly, 4> main;  ///< x, y, dx, dy at the output plane
  SparsePoly modulation;           ///< transmittance (M_F)
  std::vector<Aperture> apertures;
  double output_dir = 1;  ///< sign of dz at the output plane (-1 after an odd number of mirrors)
  /// How the polynomials were made, and where they hold: a fit is valid over the box of inputs
  /// it was trained on (x, y, dx, dy[, lambda - lambda0]); a Taylor expansion has no box
  /// (fitted = false). Stored in the blob.
  InputDomain domain;
  /// The variables the polynomials (and the domain box) are in; see InputVariables.
  InputVariables input;
  /// The rotationally symmetric form of these polynomials (compile/symmetric_form.h), for a lens
  /// that has one: recovered once by compile_lens (a fit makes it directly) and by read_blob, kept
  /// up to date by pruning, and read by the evaluation plan of the CPU evaluator and every
  /// emitter. Code that edits the polynomials must reset it (or set it to the edited form).
  std::optional<SymmetricForm> symmetric;
  /// The lens's two-reflection ghosts (compile --ghosts), each a system of the same variables
  /// without ghosts of its own; stored in the blob (version 5) and emitted as PREFIX_ghost_trace.
  std::vector<CompiledGhost> ghosts;
  ParaxialData paraxial;       ///< at lambda0 (not stored in the blob)
  double compile_seconds = 0;  ///< not stored in the blob
  FitSummary fit;              ///< not stored in the blob
};

/// Terms of the aperture tests of `compiled`, and of all its polynomials (ray map, transmittance,
/// apertures).
std::size_t aperture_terms(const CompiledLens& compiled);
std::size_t total_terms(const CompiledLens& compiled);

/// What a compile needs, estimated before it starts from the degree D, the variable count N and
/// the number of surfaces S. The dense engine (docs/poly-engine.md) holds the product table of
/// MonomialIndex, one u32 per pair of monomials whose degrees sum to <= D: C(2N + D, 2N) entries;
/// about a hundred dense polynomials of C(N + D, N) doubles are alive during the trace; and the
/// result keeps (5 + 2 S) sparse polynomials of up to C(N + D, N) terms. The time is one pass of
/// products per surface, about 20 ns per table entry (measured on the 2-core build machine).
struct CompileCost {
  int num_vars = 4;
  int degree = 5;
  std::size_t surfaces = 0;
  double product_table_bytes = 0;  ///< the MonomialIndex of (N, D), bytes
  double polynomial_bytes = 0;     ///< the dense polynomials alive during the trace, bytes
  double result_bytes = 0;         ///< the sparse polynomials of the CompiledLens, bytes
  double bytes = 0;                ///< all of it, bytes
  double seconds = 0;              ///< estimated compile time, s
};
CompileCost estimate_compile_cost(const Lens& lens, const CompileOptions& options);

/// The memory this process may use, bytes: the physical memory (sysconf), or the cgroup's limit
/// when that is lower.
double machine_memory_bytes();

/// Throws Error when `cost` needs more than `memory_bytes`:
/// "--degree 15 with 5 variables needs about X GiB, more than the Y GiB this machine has".
void check_compile_cost(const CompileCost& cost, double memory_bytes);

/// Throws Error("--wavelength", ...) unless `lambda0_nm` is within 200..20000 nm and the range of
/// every glass of `lens`.
void check_wavelength(const Lens& lens, double lambda0_nm);

/// Compiles `lens`. Throws Error on impossible options (degree out of range, reverse with mirrors)
/// and on compiles the machine's memory cannot hold (check_compile_cost).
CompiledLens compile_lens(const Lens& lens, const CompileOptions& options = {});

/// One ghost (optics/ghost.h) compiled as its own system.
struct CompiledGhost {
  GhostPath path;
  /// The ghost's transmittance on the axis ray (reflectances times transmittances and
  /// absorption): how bright it is against the direct image's ~1, so renderers can skip it.
  double intensity = 0;
  CompiledLens system;
};

/// Compiles every two-reflection ghost of `lens` (ghost_paths) with `options` (not reverse), each
/// a CompiledLens of the lens unfolded along its path (ghost_lens); keeps those of at least
/// `min_intensity` and, with max_ghosts > 0, only that many of the brightest; in path order.
std::vector<CompiledGhost> compile_ghosts(const Lens& lens, const CompileOptions& options, double min_intensity = 0,
                                          int max_ghosts = 0);

/// The standard ray set's options that match a compiled lens (its wavelength, variables and
/// direction).
RaySetOptions ray_set_options_for(const CompiledLens& compiled, int target_rays);

/// What the exact tracer must trace to reproduce `compiled`: the lens as traced (reversed with
/// reverse) and the options that put its output plane where the polynomials' is.
struct ExactReference {
  Lens lens;
  TraceOptions options;
};
ExactReference exact_reference(const Lens& lens, const CompiledLens& compiled);

/// Evaluates the compiled polynomials for one ray: position, direction, transmittance and the
/// aperture tests, exactly as the generated OpenCL C does (in double).
TraceResult evaluate_compiled(const CompiledLens& compiled, const RayIn& ray);

/// Whether the ray lies in the domain the polynomials hold for (always for a Taylor expansion):
/// its fit's variables (InputVariables) within the box InputDomain. polyopt_blob_in_domain is the
/// same test in C.
bool in_domain(const CompiledLens& compiled, const RayIn& ray);

}  // namespace polyopt
