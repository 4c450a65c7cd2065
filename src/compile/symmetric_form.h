// The rotationally symmetric form of a compiled lens, for faster generated code.
//
// A lens of rotationally symmetric surfaces (mirror symmetric too, as all of polyopt's are)
// maps a ray so that every output vector is a combination of the input position and direction
// with coefficients that depend only on the invariants rho = x^2 + y^2, mu = dx^2 + dy^2 and
// nu = x dx + y dy (and the wavelength):
//   (x', y') = A (x, y) + B (dx, dy),  (dx', dy') = C (x, y) + D (dx, dy),  T = T(rho, mu, nu)
// and likewise each aperture position. A and B have far fewer terms than x' and y' (at degree 5,
// 10 each against 40), and a rim test needs only A^2 rho + 2 A B nu + B^2 mu <= r^2.
// find_symmetric_form() recovers A, B, ... from the polynomials by least squares and accepts
// them only if they reproduce every coefficient; it returns nothing for other lenses.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "compile/sparse_poly.h"

namespace polyopt {

struct CompiledLens;

/// An output vector as a * (x, y) + b * (dx, dy); a and b are polynomials in the invariants
/// (variables rho, mu, nu[, dl]).
struct RadialPair {
  SparsePoly a, b;
};

struct SymmetricForm {
  int num_invariants = 3;  ///< rho, mu, nu, and dl = lambda - lambda0 for spectral lenses
  RadialPair position, direction;
  SparsePoly transmittance;
  std::vector<RadialPair> apertures;  ///< in the order of CompiledLens::apertures
};

/// The exponents (a, b, c, e) of the invariant monomials rho^a mu^b nu^c dl^e of ray degree
/// 2 (a + b + c) + e <= max_degree (e = 0 unless spectral): the basis of every polynomial of
/// the symmetric form, recovered or fitted.
std::vector<std::array<int, 4>> invariant_exponents(int max_degree, bool spectral);

/// Recovers the form from the general polynomials (a least-squares solve per polynomial).
/// compile_lens and read_blob call it once and keep the result in CompiledLens::symmetric;
/// everything else reads that.
std::optional<SymmetricForm> find_symmetric_form(const CompiledLens& compiled);

/// Writes `form` back into the general polynomials of `compiled` (x' = A x + B dx, ...), at
/// its degree: the inverse of find_symmetric_form, used after editing the form (pruning).
void expand_symmetric_form(const SymmetricForm& form, CompiledLens& compiled);  // also sets compiled.symmetric

}  // namespace polyopt
