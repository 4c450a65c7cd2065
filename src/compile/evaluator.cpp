#include "compile/evaluator.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "compile/symmetric_form.h"

namespace polyopt {
namespace {

constexpr std::size_t kBlock = 8;

std::uint64_t key_of(const std::uint8_t* e, int n) {
  std::uint64_t k = 0;
  for (int v = 0; v < n; ++v) k |= static_cast<std::uint64_t>(e[v]) << (8 * v);
  return k;
}
int degree_of(std::uint64_t k) {
  int d = 0;
  for (int v = 0; v < 8; ++v) d += static_cast<int>((k >> (8 * v)) & 0xff);
  return d;
}

}  // namespace

BatchEvaluator::BatchEvaluator(const CompiledLens& c)
    : num_vars_(c.num_vars), lambda0_(c.wavelength_nm), input_(c.input) {
  // A rotationally symmetric lens is evaluated in its symmetric form (compile/symmetric_form.h):
  // the same values from about a quarter of the terms. The sums are then, in order, A and B of
  // the position, C and D of the direction, the transmittance, and A and B of each aperture.
  const std::optional<SymmetricForm> form = find_symmetric_form(c);
  symmetric_ = form.has_value();
  slot_vars_ = symmetric_ ? form->num_invariants : num_vars_;
  std::vector<const SparsePoly*> main_polys, aperture_a, aperture_b;
  if (symmetric_) {
    main_polys = {&form->position.a, &form->position.b, &form->direction.a, &form->direction.b, &form->transmittance};
    for (const auto& a : form->apertures) {
      aperture_a.push_back(&a.a);
      aperture_b.push_back(&a.b);
    }
  } else {
    main_polys = {&c.main[0], &c.main[1], &c.main[2], &c.main[3], &c.modulation};
    for (const auto& a : c.apertures) {
      aperture_a.push_back(&a.x);
      aperture_b.push_back(&a.y);
    }
  }
  std::vector<const SparsePoly*> polys = main_polys;
  polys.insert(polys.end(), aperture_a.begin(), aperture_a.end());
  polys.insert(polys.end(), aperture_b.begin(), aperture_b.end());
  const int nv = slot_vars_;
  // The monomials needed, closed under "parent": remove one from the last non-zero exponent.
  std::map<std::uint64_t, int> needed;  // key -> 0
  for (const SparsePoly* p : polys)
    for (std::size_t t = 0; t < p->num_terms(); ++t) {
      std::uint64_t k = key_of(p->term_exponents(t), nv);
      while (degree_of(k) >= 2 && needed.emplace(k, 0).second) {
        int last = 0;
        for (int v = 0; v < nv; ++v)
          if ((k >> (8 * v)) & 0xff) last = v;
        k -= std::uint64_t(1) << (8 * last);
      }
    }
  std::vector<std::uint64_t> keys;
  keys.push_back(0);
  for (int v = 0; v < nv; ++v) keys.push_back(std::uint64_t(1) << (8 * v));
  std::vector<std::uint64_t> products;
  for (const auto& [k, unused] : needed) products.push_back(k);
  std::stable_sort(products.begin(), products.end(),
                   [](std::uint64_t a, std::uint64_t b) { return degree_of(a) < degree_of(b); });
  keys.insert(keys.end(), products.begin(), products.end());
  std::map<std::uint64_t, std::uint32_t> slot_of;
  for (std::size_t i = 0; i < keys.size(); ++i) slot_of[keys[i]] = static_cast<std::uint32_t>(i);
  parent_.assign(keys.size(), 0);
  var_.assign(keys.size(), 0);
  for (std::size_t i = 1 + nv; i < keys.size(); ++i) {
    const std::uint64_t k = keys[i];
    int last = 0;
    for (int v = 0; v < nv; ++v)
      if ((k >> (8 * v)) & 0xff) last = v;
    parent_[i] = slot_of.at(k - (std::uint64_t(1) << (8 * last)));
    var_[i] = static_cast<std::uint8_t>(last);
  }
  for (const SparsePoly* p : main_polys) main_.push_back(make_sum(*p, slot_of));
  for (std::size_t a = 0; a < c.apertures.size(); ++a) {
    aperture_x_.push_back(make_sum(*aperture_a[a], slot_of));
    aperture_y_.push_back(make_sum(*aperture_b[a], slot_of));
    radius2_.push_back(c.apertures[a].radius * c.apertures[a].radius);
    aperture_surface_.push_back(c.apertures[a].surface);
    aperture_stop_.push_back(c.apertures[a].stop);
  }
}

BatchEvaluator::Sum BatchEvaluator::make_sum(const SparsePoly& p, const std::map<std::uint64_t, std::uint32_t>& slot_of) const {
  Sum s;
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    if (p.coefficients[t] == 0) continue;
    const std::uint64_t k = key_of(p.term_exponents(t), slot_vars_);
    s.slot.push_back(slot_of.at(k));
    s.coefficient.push_back(p.coefficients[t]);
  }
  return s;
}

void BatchEvaluator::evaluate(const RayIn* rays, std::size_t n, TraceResult* out) const {
  evaluate_batch(*this, rays, n, out);
}

// The loops below are written for the compiler to vectorise across the rays of a block. Debian
// builds for baseline x86-64 (SSE2, two doubles a vector); cloning the function for AVX2 + FMA
// and AVX-512 (the x86-64-v3 and -v4 levels, chosen by the CPU's features at load time) lets it
// use the wider units where the machine has them.
// The hot loops sit in a lambda, inlined so that they are compiled for each clone's target.
#if defined(__GNUC__)
#define POLYOPT_ALWAYS_INLINE __attribute__((always_inline))
#else
#define POLYOPT_ALWAYS_INLINE
#endif
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#endif
void evaluate_batch(const BatchEvaluator& e, const RayIn* rays, std::size_t n, TraceResult* out) {
  const auto& parent_ = e.parent_;
  const auto& var_ = e.var_;
  const auto& main_ = e.main_;
  const auto& aperture_x_ = e.aperture_x_;
  const auto& aperture_y_ = e.aperture_y_;
  const auto& radius2_ = e.radius2_;
  const auto& aperture_surface_ = e.aperture_surface_;
  const auto& aperture_stop_ = e.aperture_stop_;
  const int num_vars_ = e.num_vars_;
  const double lambda0_ = e.lambda0_;
  const bool symmetric = e.symmetric_;
  const std::size_t slot_vars = static_cast<std::size_t>(e.slot_vars_);
  using Sum = BatchEvaluator::Sum;
  const std::size_t slots = parent_.size();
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
      if (ok[l]) e.input_.apply(v);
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
    for (std::size_t i = 1 + slot_vars; i < slots; ++i) m[i] = m[parent_[i]] * m[1 + var_[i]];
    // Eight partial sums, so consecutive terms do not wait on each other's additions (an FMA
    // takes about four cycles and two can start each cycle).
    auto sum = [&](const Sum& s) POLYOPT_ALWAYS_INLINE {
      Lanes part[8] = {};
      const std::size_t n_terms = s.slot.size();
      const double* c = s.coefficient.data();
      const std::uint32_t* slot = s.slot.data();
      std::size_t t = 0;
      for (; t + 8 <= n_terms; t += 8)
        for (std::size_t k = 0; k < 8; ++k) part[k] += c[t + k] * m[slot[t + k]];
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
    for (std::size_t a = 0; a < aperture_x_.size(); ++a) {
      sum(aperture_x_[a]);
      ax = value;
      sum(aperture_y_[a]);
      // Generic: |(ax, ay)|^2. Symmetric: |A (x, y) + B (dx, dy)|^2 = A^2 rho + 2 A B nu + B^2 mu.
      const Lanes r2 = symmetric ? ax * ax * m[1] + 2.0 * ax * value * m[3] + value * value * m[2]
                                 : ax * ax + value * value;
      for (std::size_t l = 0; l < kBlock; ++l)
        if (reason[l] == BlockReason::none && !(r2[l] <= radius2_[a])) {
          reason[l] = aperture_stop_[a] ? BlockReason::stop : BlockReason::rim;
          surface[l] = aperture_surface_[a];
        }
    }
    Lanes y[5];
    for (int k = 0; k < 5; ++k) {
      sum(main_[k]);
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
        surface[l] = static_cast<int>(aperture_x_.size());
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

}  // namespace polyopt
