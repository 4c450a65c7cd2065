// Fast CPU evaluation of a compiled lens: it interprets the lens's evaluation plan
// (compile/eval_plan.h, the same plan every emitted target spells out), so every monomial used by
// any polynomial is computed once, as a lower monomial times one variable, and the rays go
// through in blocks so the compiler can vectorise across them. Same results as
// evaluate_compiled (the reference), to round-off.
#pragma once

#include <cstdint>
#include <vector>

#include "compile/compiler.h"
#include "compile/eval_plan.h"

namespace polyopt {

class BatchEvaluator {
 public:
  explicit BatchEvaluator(const CompiledLens& compiled);
  /// Evaluates `n` rays; out[i] as evaluate_compiled(compiled, rays[i]).
  void evaluate(const RayIn* rays, std::size_t n, TraceResult* out) const;
  std::size_t num_monomials() const { return plan_.monomials.size(); }
  const EvalPlan& plan() const { return plan_; }

 private:
  friend void evaluate_batch(const BatchEvaluator& e, const RayIn* rays, std::size_t n, TraceResult* out);
  EvalPlan plan_;
  std::vector<double> radius2_;
  std::vector<double> obscuration2_;  ///< 0 where an aperture has no obscuration
};

}  // namespace polyopt
