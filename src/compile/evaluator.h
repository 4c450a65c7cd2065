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

/// How the evaluator spells the plan's arithmetic (for count_operations): eight partial sums per
/// polynomial, each from 0, finiteness by std::isfinite.
inline constexpr PlanArithmetic kEvaluatorArithmetic{8, 0, true, false};

class BatchEvaluator {
 public:
  explicit BatchEvaluator(const CompiledLens& compiled);
  /// Evaluates `n` rays; out[i] as evaluate_compiled(compiled, rays[i]).
  void evaluate(const RayIn* rays, std::size_t n, TraceResult* out) const;
  /// The same on `threads` threads (0 = all cores, base/parallel.h), each on a contiguous
  /// chunk of whole blocks: every ray is evaluated alone, so the results are the same bits
  /// whatever the number of threads.
  void evaluate(const RayIn* rays, std::size_t n, TraceResult* out, unsigned threads) const;
  std::size_t num_monomials() const { return plan_.monomials.size(); }
  const EvalPlan& plan() const { return plan_; }

 private:
  friend void evaluate_batch(const BatchEvaluator& e, const RayIn* rays, std::size_t n, TraceResult* out);
  EvalPlan plan_;
  std::vector<double> radius2_;
  std::vector<double> obscuration2_;  ///< 0 where an aperture has no obscuration
};

/// The accuracy of `compiled` over `set` (made with ray_set_options_for(compiled, ...)) against
/// the exact tracer, both on the CPU: what `polyopt compile` reports.
Accuracy cpu_accuracy(const Lens& lens, const CompiledLens& compiled, const RaySet& set);

}  // namespace polyopt
