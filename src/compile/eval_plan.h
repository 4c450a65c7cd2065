// The evaluation plan of a compiled lens: the one definition of "evaluate a compiled lens" that
// the CPU evaluator interprets and every emitted target (OpenCL C, CUDA, C99) spells out.
//
// A plan is a list of monomial slots and sums over them. Slot 0 is the constant 1, slots
// 1..slot_vars the variables (the ray's x, y, dx, dy[, dl], or for a rotationally symmetric lens
// its invariants rho, mu, nu[, dl], compile/symmetric_form.h), and every later slot a product
// parent * variable of an earlier one: each monomial any polynomial needs is computed once and
// shared. The products the aperture tests need come first, so a generated kernel can test the
// apertures before it computes the rest. Then the aperture tests in order (|position|^2 <= r^2,
// and >= the obscuration's radius^2 where the surface has one),
// the four outputs and the transmittance.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "compile/compiler.h"

namespace polyopt {

/// A polynomial as coefficient * slot terms (its non-zero terms, in the polynomial's order).
struct PlanSum {
  std::vector<std::uint32_t> slot;
  std::vector<double> coefficient;
};

struct PlanMonomial {
  std::array<std::uint8_t, 5> exponents{};  ///< in the plan's variables
  std::uint32_t parent = 0;                 ///< slot of the lower monomial (products only)
  std::uint8_t var = 0;                     ///< the variable it is multiplied by, 0-based
  bool used = false;                        ///< read by a sum or by a later product
};

struct PlanAperture {
  int surface = 0;
  bool stop = false;
  double radius = 0;
  double obscuration = 0;  ///< mm; > 0: also |position|^2 >= obscuration^2 (Aperture::passes)
  /// The position on the surface: (a, b) = (x, y); symmetric: a (x, y) + b (dx, dy), so that
  /// |position|^2 = a^2 rho + 2 a b nu + b^2 mu.
  PlanSum a, b;
};

struct EvalPlan {
  int num_vars = 4;        ///< of the ray: 4, or 5 with the wavelength
  bool symmetric = false;  ///< in the rotationally symmetric form
  int slot_vars = 4;       ///< the plan's variables: num_vars, or num_vars - 1 invariants
  double lambda0 = 550;    ///< nm; the last variable of a spectral lens is lambda - lambda0
  /// The change from the ray to the variables, made first (after checking the ray as given);
  /// the identity but for fits (CompiledLens::input).
  InputVariables input;
  std::vector<PlanMonomial> monomials;
  std::size_t aperture_products = 0;  ///< products (after the variables) computed before the tests
  /// x, y, dx, dy, transmittance; symmetric: pa, pb, da, db, transmittance with
  /// (x', y') = pa (x, y) + pb (dx, dy) and (dx', dy') = da (x, y) + db (dx, dy).
  std::array<PlanSum, 5> outputs;
  std::vector<PlanAperture> apertures;

  std::size_t first_product() const { return 1 + static_cast<std::size_t>(slot_vars); }
  std::size_t num_products() const { return monomials.size() - first_product(); }
};

/// The plan of `lens`; in the symmetric form when the lens has one (CompiledLens::symmetric)
/// and `use_symmetry`.
EvalPlan make_eval_plan(const CompiledLens& lens, bool use_symmetry = true);

/// Any polynomials written over one set of shared monomials: the plan's products (nothing but
/// `plan.monomials` and its variable counts are set) and each polynomial as a sum, in the order
/// given. The aperture sampler (emit/sampling_emitter.h) passes a system's values and their
/// derivative polynomials together, so that the Jacobian costs sums, not new monomials.
struct SumPlan {
  EvalPlan plan;
  std::vector<PlanSum> sums;
};
/// `polys` in `slot_vars` variables: the ray's (x, y, dx, dy[, dl]), or with `symmetric` the
/// invariants (rho, mu, nu[, dl]).
SumPlan make_sum_plan(const std::vector<const SparsePoly*>& polys, int slot_vars, bool symmetric);

/// How a writer of the plan (an emitted target, the CPU evaluator) spells its arithmetic where
/// the plan leaves a choice, so that its operations can be counted (count_operations).
struct PlanArithmetic {
  /// A sum of more than `split_above` terms goes into `chains` partial sums (terms 0, chains,
  /// 2 chains, ... in the first), added at the end; a shorter one is one chain.
  std::size_t chains = 1;
  std::size_t split_above = 0;
  /// The partial sums start at 0 (every term, the constant's too, a multiply-add); otherwise a
  /// chain starts with its first term (a multiply, or nothing for the constant).
  bool from_zero = false;
  /// Finiteness is tested as v - v == 0 (one subtraction per value), not by a library call.
  bool finite_by_subtraction = false;
};

/// Floating-point operations per ray (comparisons are not counted).
struct PlanOperations {
  double fma = 0;       ///< multiply-adds: a term c * m added into a sum, x * x + y * y's second half
  double other = 0;     ///< other flops: multiplies (every product), additions, subtractions
  double sqrt_div = 0;  ///< square roots, divisions and asin (the fit's input change)
  /// Flops as usually counted: a multiply-add is two.
  double flops() const { return 2 * fma + other + sqrt_div; }
  PlanOperations& operator+=(const PlanOperations& o) {
    fma += o.fma;
    other += o.other;
    sqrt_div += o.sqrt_div;
    return *this;
  }
};

/// The operations one ray costs in `plan` written with `arithmetic`: the input checks, the fit's
/// change of variables, the invariants, every product, every sum, the aperture tests and the
/// output checks, each as the emitter (emit/emitter.h) and the evaluator (compile/evaluator.h)
/// write them.
PlanOperations count_operations(const EvalPlan& plan, const PlanArithmetic& arithmetic);
/// The products and sums of `s` alone, written with `arithmetic`.
PlanOperations count_operations(const SumPlan& s, const PlanArithmetic& arithmetic);

}  // namespace polyopt
