// Fast CPU evaluation of a compiled lens: every monomial used by any polynomial (ray map,
// transmittance, apertures) is computed once, as a lower monomial times one variable, and the
// rays go through in blocks so the compiler can vectorise across them. Same results as
// evaluate_compiled (the reference), to round-off.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include "compile/compiler.h"

namespace polyopt {

class BatchEvaluator {
 public:
  explicit BatchEvaluator(const CompiledLens& compiled);
  /// Evaluates `n` rays; out[i] as evaluate_compiled(compiled, rays[i]).
  void evaluate(const RayIn* rays, std::size_t n, TraceResult* out) const;
  std::size_t num_monomials() const { return parent_.size(); }

 private:
  struct Sum {
    std::vector<std::uint32_t> slot;
    std::vector<double> coefficient;
  };
  Sum make_sum(const SparsePoly& p, const std::map<std::uint64_t, std::uint32_t>& slot_of) const;
  friend void evaluate_batch(const BatchEvaluator& e, const RayIn* rays, std::size_t n, TraceResult* out);

  int num_vars_ = 4;
  bool symmetric_ = false;  ///< evaluating the rotationally symmetric form
  int slot_vars_ = 4;       ///< variables of the monomials: the ray's, or the invariants
  double lambda0_ = 550;
  InputVariables input_;  ///< applied to each ray first
  // Monomial slots: 0 is 1, 1..num_vars the variables, then products parent * variable.
  std::vector<std::uint32_t> parent_;
  std::vector<std::uint8_t> var_;
  std::vector<Sum> main_;   // x, y, dx, dy, transmittance
  std::vector<Sum> aperture_x_, aperture_y_;
  std::vector<double> radius2_;
  std::vector<int> aperture_surface_;
  std::vector<bool> aperture_stop_;
};

}  // namespace polyopt
