// Fitted polynomial systems: the same outputs as the Taylor expansion of compile_lens (the main
// system, the transmittance and every aperture test), found by least squares on rays traced
// through the exact tracer over the domain the lens is used in, instead of by expanding the
// lens about its axis ray. Taylor expansion is exact at the axis and fails toward the rim of
// the field and the pupil of fast and wide lenses; a fit spreads the error over the whole domain.
//
// The domain (docs/fitting.md): field points uniformly over the box of the field the sensor
// covers (directions for an object at infinity, object points for a finite object, sensor
// points with reverse), and for each, rays aimed at points spread uniformly over a disc 8 %
// larger than the real stop (as lens-design programs aim rays), with wavelengths uniform over
// 400-700 nm when spectral. Rays that pass every aperture train the main system and the
// transmittance; rays that reach a surface past every earlier aperture (with a 5 % margin)
// train that surface's aperture test, so that the tests block what the lens blocks.
//
// The basis: a lens of rotationally symmetric surfaces is fitted in its symmetric form
// (compile/symmetric_form.h: A (x, y) + B (dx, dy) with A, B polynomials in the invariants), so
// it stays symmetric and has far fewer unknowns; other lenses (cylinders) in the monomials of
// the parity the lens's two mirror planes allow. Variables are scaled to the domain, the least
// squares problems solved by Householder QR (Eigen; with column pivoting where the rays leave
// the basis rank deficient), never by the normal equations. With max_terms, each output keeps
// that many basis functions, chosen greedily by orthogonal least squares (the column that most
// reduces the residual after orthogonalising against those already chosen).
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "compile/compiler.h"
#include "compile/symmetric_form.h"

namespace polyopt {

/// Fills `out.main`, `out.modulation`, `out.apertures`, `out.domain` and `out.fit` by a fit.
/// `lens` is the prescription; `traced` the lens as traced (reversed with reverse), whose
/// surfaces from `first_aperture` on are the apertures; `out` has its variables, degree,
/// wavelength, direction and image distance set. Throws Error when no ray passes the lens.
void fit_lens(const Lens& lens, const Lens& traced, std::size_t first_aperture, double traced_image_distance,
              const CompileOptions& options, CompiledLens& out);

/// The least-squares core on its own (for tests and tools): fits `values` at the `inputs`
/// (x, y, dx, dy, lambda - lambda0; num_vars of them used) by the monomials of total degree <=
/// `degree` whose degree in (x, dx) has parity px and in (y, dy) parity py, with at most
/// max_terms of them (0 = all) chosen greedily.
SparsePoly fit_parity_polynomial(const std::vector<std::array<double, 5>>& inputs, const std::vector<double>& values,
                                 int degree, int num_vars, int px, int py, int max_terms = 0);

/// The same for a vector output in the symmetric form: values (fx, fy) = a (x, y) + b (dx, dy),
/// a and b polynomials in the invariants of ray degree <= degree - 1.
RadialPair fit_radial_pair(const std::vector<std::array<double, 5>>& inputs,
                           const std::vector<std::array<double, 2>>& values, int degree, bool spectral,
                           int max_terms = 0);

}  // namespace polyopt
