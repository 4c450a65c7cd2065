#include "compile/evaluator.h"

#include <algorithm>
#include <cmath>

#include "base/cpu_dispatch.h"
#include "base/parallel.h"

namespace polyopt {
namespace {

constexpr std::size_t kBlock = 8;

}  // namespace

BatchEvaluator::BatchEvaluator(const CompiledLens& c) : plan_(make_eval_plan(c)) {
  for (const PlanAperture& a : plan_.apertures) {
    radius2_.push_back(a.radius * a.radius);
    obscuration2_.push_back(a.obscuration * a.obscuration);
  }
}

void BatchEvaluator::evaluate(const RayIn* rays, std::size_t n, TraceResult* out) const {
  evaluate_batch(*this, rays, n, out);
}

void BatchEvaluator::evaluate(const RayIn* rays, std::size_t n, TraceResult* out, unsigned threads) const {
  // A thread is worth starting for a few thousand rays (some 100 us of work), not for fewer.
  constexpr std::size_t kRaysPerThread = 2048;
  parallel_chunks(
      n, threads == 0 ? hardware_threads() : threads, kBlock, kRaysPerThread,
      [&](std::size_t begin, std::size_t end) { evaluate_batch(*this, rays + begin, end - begin, out + begin); });
}

// The loops below are written for the compiler to vectorise across the rays of a block, in a
// function cloned for the machine's vector units (base/cpu_dispatch.h); the hot loops sit in a
// lambda, inlined so that they are compiled for each clone's target.
POLYOPT_CPU_CLONES void evaluate_batch(const BatchEvaluator& e, const RayIn* rays, std::size_t n, TraceResult* out) {
  const EvalPlan& plan = e.plan_;
  const auto& monomials = plan.monomials;
  const auto& radius2_ = e.radius2_;
  const auto& obscuration2_ = e.obscuration2_;
  const int num_vars_ = plan.num_vars;
  const double lambda0_ = plan.lambda0;
  const bool symmetric = plan.symmetric;
  const std::size_t first_product = plan.first_product();
  using Sum = PlanSum;
  const std::size_t slots = monomials.size();
  // One value per ray of the block, as a vector type so every operation works on the whole
  // block (GCC and Clang lower it to the widest vectors the target has). The monomials live in
  // a buffer aligned by hand: a vector type's alignment is lost when it is a template argument.
  typedef double Lanes __attribute__((vector_size(kBlock * sizeof(double))));
  std::vector<double> storage((slots + 1) * kBlock);
  const auto base = reinterpret_cast<std::uintptr_t>(storage.data());
  Lanes* const m = reinterpret_cast<Lanes*>((base + sizeof(Lanes) - 1) / sizeof(Lanes) * sizeof(Lanes));
  Lanes value, vx, vy, vdx, vdy, vdl;
  for (std::size_t start = 0; start < n; start += kBlock) {
    const std::size_t count = std::min(kBlock, n - start);
    bool ok[kBlock];
    // Variables of each lane (padding lanes repeat the last ray).
    for (std::size_t l = 0; l < kBlock; ++l) {
      const RayIn& r = rays[start + std::min(l, count - 1)];
      ok[l] = std::isfinite(r.x) && std::isfinite(r.y) && std::isfinite(r.dx) && std::isfinite(r.dy) &&
              (num_vars_ == 4 || std::isfinite(r.lambda_nm)) && r.dx * r.dx + r.dy * r.dy < 1.0;
      double v[4] = {r.x, r.y, r.dx, r.dy};
      if (ok[l]) plan.input.apply(v);  // the fit's variables, where the plan has them
      vx[l] = v[0];
      vy[l] = v[1];
      vdx[l] = v[2];
      vdy[l] = v[3];
      vdl[l] = r.lambda_nm - lambda0_;
    }
    m[0] = Lanes{} + 1.0;
    if (symmetric) {
      m[1] = vx * vx + vy * vy;
      m[2] = vdx * vdx + vdy * vdy;
      m[3] = vx * vdx + vy * vdy;
      if (num_vars_ == 5) m[4] = vdl;
    } else {
      m[1] = vx;
      m[2] = vy;
      m[3] = vdx;
      m[4] = vdy;
      if (num_vars_ == 5) m[5] = vdl;
    }
    for (std::size_t i = first_product; i < slots; ++i) m[i] = m[monomials[i].parent] * m[1 + monomials[i].var];
    // Eight partial sums, so consecutive terms do not wait on each other's additions (an FMA
    // takes about four cycles and two can start each cycle).
    constexpr std::size_t kParts = kEvaluatorArithmetic.chains;
    static_assert(kParts == 8, "the partial sums are added as eight below");
    auto sum = [&](const Sum& s) POLYOPT_ALWAYS_INLINE {
      Lanes part[kParts] = {};
      const std::size_t n_terms = s.slot.size();
      const double* c = s.coefficient.data();
      const std::uint32_t* slot = s.slot.data();
      std::size_t t = 0;
      for (; t + kParts <= n_terms; t += kParts)
        for (std::size_t k = 0; k < kParts; ++k) part[k] += c[t + k] * m[slot[t + k]];
      for (; t < n_terms; ++t) part[0] += c[t] * m[slot[t]];
      value = ((part[0] + part[1]) + (part[2] + part[3])) + ((part[4] + part[5]) + (part[6] + part[7]));
    };
    BlockReason reason[kBlock];
    int surface[kBlock];
    for (std::size_t l = 0; l < kBlock; ++l) {
      reason[l] = ok[l] ? BlockReason::none : BlockReason::invalid_ray;
      surface[l] = -1;
    }
    Lanes ax;
    for (std::size_t a = 0; a < plan.apertures.size(); ++a) {
      const PlanAperture& ap = plan.apertures[a];
      sum(ap.a);
      ax = value;
      sum(ap.b);
      // Generic: |(ax, ay)|^2. Symmetric: |A (x, y) + B (dx, dy)|^2 = A^2 rho + 2 A B nu + B^2 mu.
      const Lanes r2 =
          symmetric ? ax * ax * m[1] + 2.0 * ax * value * m[3] + value * value * m[2] : ax * ax + value * value;
      // The obscuration's test only where there is one: a symmetric r2 may round below 0 on axis.
      const bool obscured = obscuration2_[a] > 0;
      for (std::size_t l = 0; l < kBlock; ++l)
        if (reason[l] == BlockReason::none && !(r2[l] <= radius2_[a] && (!obscured || r2[l] >= obscuration2_[a]))) {
          reason[l] = ap.stop ? BlockReason::stop : BlockReason::rim;
          surface[l] = ap.surface;
        }
    }
    Lanes y[5];
    for (int k = 0; k < 5; ++k) {
      sum(plan.outputs[k]);
      y[k] = value;
    }
    if (symmetric) {
      const Lanes pa = y[0], pb = y[1], da = y[2], db = y[3];
      y[0] = pa * vx + pb * vdx;
      y[1] = pa * vy + pb * vdy;
      y[2] = da * vx + db * vdx;
      y[3] = da * vy + db * vdy;
    }
    for (std::size_t l = 0; l < count; ++l) {
      TraceResult& r = out[start + l];
      r = TraceResult{};
      if (reason[l] == BlockReason::none &&
          !(std::isfinite(y[0][l]) && std::isfinite(y[1][l]) && std::isfinite(y[2][l]) && std::isfinite(y[3][l]) &&
            std::isfinite(y[4][l]) && y[2][l] * y[2][l] + y[3][l] * y[3][l] < 1.0)) {
        reason[l] = BlockReason::miss;
        surface[l] = static_cast<int>(plan.apertures.size());
      }
      r.reason = reason[l];
      r.surface = surface[l];
      if (reason[l] != BlockReason::none) continue;
      r.x = y[0][l];
      r.y = y[1][l];
      r.dx = y[2][l];
      r.dy = y[3][l];
      r.transmittance = y[4][l];
    }
  }
}

Accuracy cpu_accuracy(const Lens& lens, const CompiledLens& compiled, const RaySet& set) {
  const ExactReference reference = exact_reference(lens, compiled);
  std::vector<TraceResult> exact, poly(set.rays.size());
  for (const RayIn& r : set.rays) exact.push_back(trace_exact(reference.lens, r, reference.options));
  // The plan's evaluator, not evaluate_compiled (the reference it is tested against): at degree
  // 11 with the wavelength the reference spends seconds on what the plan does in milliseconds.
  BatchEvaluator(compiled).evaluate(set.rays.data(), set.rays.size(), poly.data());
  return compare_results(exact, poly, set.field);
}

}  // namespace polyopt
