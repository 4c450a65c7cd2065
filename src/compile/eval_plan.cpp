#include "compile/eval_plan.h"

#include <algorithm>
#include <map>
#include <optional>

#include "compile/symmetric_form.h"

namespace polyopt {
namespace {

using Exponents = std::array<std::uint8_t, 5>;

int degree_of(const Exponents& e) { return e[0] + e[1] + e[2] + e[3] + e[4]; }

/// Graded order, as MonomialIndex numbers monomials: by degree, then by descending exponents.
struct GradedOrder {
  bool operator()(const Exponents& a, const Exponents& b) const {
    const int da = degree_of(a), db = degree_of(b);
    if (da != db) return da < db;
    return a > b;
  }
};

/// How a monomial of degree >= 2 is computed: parent times variable `var` (-1: not chosen yet).
struct Product {
  Exponents parent{};
  int var = -1;
  bool for_apertures = false;  ///< computed before the aperture tests
};
using Products = std::map<Exponents, Product, GradedOrder>;

Exponents term_exponents(const SparsePoly& p, std::size_t t) {
  Exponents e{};
  for (int v = 0; v < p.num_vars; ++v) e[v] = p.term_exponents(t)[v];
  return e;
}

void add_monomials(const SparsePoly& p, bool for_apertures, Products& products) {
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    if (p.coefficients[t] == 0) continue;
    const Exponents e = term_exponents(p, t);
    if (degree_of(e) < 2) continue;
    Product product;
    product.for_apertures = for_apertures;
    products.emplace(e, product);  // keeps an existing entry
  }
}

/// Chooses a parent for every monomial that has none yet, from the highest down, adding the
/// parents that are missing. A parent already planned (or a variable) is preferred, so a
/// product tree shared by all polynomials needs as few extra products as possible.
void close_products(Products& products, int num_vars) {
  for (auto it = products.end(); it != products.begin();) {
    --it;
    Product& product = it->second;
    if (product.var >= 0) continue;
    const Exponents& e = it->first;
    int chosen = -1;
    for (int v = num_vars - 1; v >= 0 && chosen < 0; --v) {
      if (e[v] == 0) continue;
      Exponents parent = e;
      --parent[v];
      if (degree_of(parent) < 2 || products.count(parent)) chosen = v;
    }
    if (chosen < 0) {
      // None available: take the last variable's, as MonomialIndex::parent does.
      for (int v = num_vars - 1; v >= 0; --v)
        if (e[v] > 0) {
          chosen = v;
          break;
        }
    }
    product.var = chosen;
    product.parent = e;
    --product.parent[chosen];
    if (degree_of(product.parent) >= 2) {
      Product missing;
      missing.for_apertures = product.for_apertures;
      products.emplace(product.parent, missing);  // lower in the order: visited later in this loop
    }
  }
}

PlanSum make_sum(const SparsePoly& p, const std::map<Exponents, std::uint32_t>& slot_of) {
  PlanSum s;
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    if (p.coefficients[t] == 0) continue;
    s.slot.push_back(slot_of.at(term_exponents(p, t)));
    s.coefficient.push_back(p.coefficients[t]);
  }
  return s;
}

/// The plan's slots: 1, the variables, the aperture products, the others (each phase in graded
/// order, so a parent always comes before its products). Returns the slot of each monomial.
std::map<Exponents, std::uint32_t> add_slots(const Products& products, EvalPlan& plan) {
  std::map<Exponents, std::uint32_t> slot_of;
  auto add_slot = [&](const Exponents& e, std::uint32_t parent, int var) {
    PlanMonomial m;
    m.exponents = e;
    m.parent = parent;
    m.var = static_cast<std::uint8_t>(var);
    slot_of[e] = static_cast<std::uint32_t>(plan.monomials.size());
    plan.monomials.push_back(m);
  };
  add_slot(Exponents{}, 0, 0);
  for (int v = 0; v < plan.slot_vars; ++v) {
    Exponents e{};
    e[v] = 1;
    add_slot(e, 0, v);
  }
  for (bool phase : {true, false})
    for (const auto& [e, product] : products)
      if (product.for_apertures == phase) {
        add_slot(e, slot_of.at(product.parent), product.var);
        plan.aperture_products += phase;
      }
  return slot_of;
}

/// Marks the slots that a sum or a product reads.
void mark_used(const std::vector<const PlanSum*>& sums, EvalPlan& plan) {
  for (const PlanSum* s : sums)
    for (std::uint32_t slot : s->slot) plan.monomials[slot].used = true;
  for (std::size_t i = plan.first_product(); i < plan.monomials.size(); ++i) {
    plan.monomials[plan.monomials[i].parent].used = true;
    plan.monomials[1 + plan.monomials[i].var].used = true;
  }
}

}  // namespace

SumPlan make_sum_plan(const std::vector<const SparsePoly*>& polys, int slot_vars, bool symmetric) {
  SumPlan s;
  s.plan.symmetric = symmetric;
  s.plan.slot_vars = slot_vars;
  s.plan.num_vars = symmetric ? slot_vars + 1 : slot_vars;
  Products products;
  for (const SparsePoly* p : polys) add_monomials(*p, false, products);
  close_products(products, slot_vars);
  const std::map<Exponents, std::uint32_t> slot_of = add_slots(products, s.plan);
  for (const SparsePoly* p : polys) s.sums.push_back(make_sum(*p, slot_of));
  std::vector<const PlanSum*> read;
  for (const PlanSum& sum : s.sums) read.push_back(&sum);
  mark_used(read, s.plan);
  return s;
}

EvalPlan make_eval_plan(const CompiledLens& lens, bool use_symmetry) {
  EvalPlan plan;
  plan.num_vars = lens.num_vars;
  plan.lambda0 = lens.wavelength_nm;
  plan.input = lens.input;
  static const std::optional<SymmetricForm> kNone;
  const std::optional<SymmetricForm>& form = use_symmetry ? lens.symmetric : kNone;
  plan.symmetric = form.has_value();
  plan.slot_vars = plan.symmetric ? form->num_invariants : lens.num_vars;
  const int nv = plan.slot_vars;

  // The polynomials, in the plan's variables: the general ones or the symmetric form's.
  std::vector<std::pair<const SparsePoly*, const SparsePoly*>> aperture_polys;
  std::array<const SparsePoly*, 5> output_polys{};
  if (plan.symmetric) {
    for (const RadialPair& a : form->apertures) aperture_polys.emplace_back(&a.a, &a.b);
    output_polys = {&form->position.a, &form->position.b, &form->direction.a, &form->direction.b, &form->transmittance};
  } else {
    for (const Aperture& a : lens.apertures) aperture_polys.emplace_back(&a.x, &a.y);
    output_polys = {&lens.main[0], &lens.main[1], &lens.main[2], &lens.main[3], &lens.modulation};
  }

  // The shared products: first those the aperture tests need, then the rest.
  Products products;
  for (const auto& [a, b] : aperture_polys) {
    add_monomials(*a, true, products);
    add_monomials(*b, true, products);
  }
  close_products(products, nv);
  for (const SparsePoly* p : output_polys) add_monomials(*p, false, products);
  close_products(products, nv);

  const std::map<Exponents, std::uint32_t> slot_of = add_slots(products, plan);

  for (std::size_t a = 0; a < aperture_polys.size(); ++a) {
    PlanAperture ap;
    ap.surface = lens.apertures[a].surface;
    ap.stop = lens.apertures[a].stop;
    ap.radius = lens.apertures[a].radius;
    ap.obscuration = lens.apertures[a].obscuration;
    ap.a = make_sum(*aperture_polys[a].first, slot_of);
    ap.b = make_sum(*aperture_polys[a].second, slot_of);
    plan.apertures.push_back(std::move(ap));
  }
  for (int k = 0; k < 5; ++k) plan.outputs[k] = make_sum(*output_polys[k], slot_of);

  // What is read: by a sum, by a product, and the invariants by the symmetric aperture test.
  std::vector<const PlanSum*> read;
  for (const PlanAperture& ap : plan.apertures) {
    read.push_back(&ap.a);
    read.push_back(&ap.b);
  }
  for (const PlanSum& s : plan.outputs) read.push_back(&s);
  mark_used(read, plan);
  if (plan.symmetric && !plan.apertures.empty())
    for (int v = 1; v <= 3; ++v) plan.monomials[v].used = true;
  return plan;
}

namespace {

/// One sum: its terms split into chains as `arithmetic` says, the chains added at the end.
PlanOperations sum_operations(const PlanSum& s, const PlanArithmetic& arithmetic) {
  PlanOperations ops;
  const std::size_t n = s.slot.size();
  if (n == 0) return ops;
  const std::size_t chains = n > arithmetic.split_above ? std::min(arithmetic.chains, n) : 1;
  if (arithmetic.from_zero) {
    // Every partial sum exists, however few the terms, and all are added.
    ops.fma = static_cast<double>(n);
    ops.other = static_cast<double>(arithmetic.chains - 1);
    return ops;
  }
  // Chain k starts with term k: a multiply (nothing for the constant); every later term is a
  // multiply-add (an addition for the constant).
  for (std::size_t t = 0; t < n; ++t) {
    const bool first = t < chains, constant = s.slot[t] == 0;
    if (first)
      ops.other += constant ? 0 : 1;
    else
      (constant ? ops.other : ops.fma) += 1;
  }
  ops.other += static_cast<double>(chains - 1);
  return ops;
}

}  // namespace

PlanOperations count_operations(const EvalPlan& plan, const PlanArithmetic& arithmetic) {
  PlanOperations ops;
  const double finite_test = arithmetic.finite_by_subtraction ? 1 : 0;
  // The input: finite (x, y, dx, dy[, dl]), dx^2 + dy^2 < 1, dl = lambda - lambda0.
  ops.other += finite_test * plan.num_vars + 1 + (plan.num_vars == 5 ? 1 : 0);
  ops.fma += 1;
  if (plan.input.pupil_angle) {
    // s2 = dx^2 + dy^2, s = sqrt(s2), to_pupil = pupil / sqrt(1 - s2), g = asin(s) / s or, near
    // the axis, 1 + s2 / 6 (a kernel vectorised across rays computes both, so both count; asin
    // counts as a square root); x + to_pupil dx, y + to_pupil dy, g dx, g dy.
    ops.other += 1 + 1 + 2;
    ops.fma += 1 + 1 + 2;
    ops.sqrt_div += 2 + 1 + 2;
  }
  if (plan.input.stretched()) {
    // q = (x^2 + y^2) / a^2, k = sqrt(2 / (1 + b + sqrt(max((1 + b)^2 - 4 b q, 0)))); k x, k y
    // (the max a select, not counted).
    ops.other += 1 + 1 + 1 + 2;
    ops.fma += 1 + 1;
    ops.sqrt_div += 3;
  }
  // The invariants rho, mu, nu: a multiply and a multiply-add each.
  if (plan.symmetric) {
    ops.other += 3;
    ops.fma += 3;
  }
  ops.other += static_cast<double>(plan.num_products());  // each product one multiply
  for (const PlanAperture& ap : plan.apertures) {
    ops += sum_operations(ap.a, arithmetic);
    ops += sum_operations(ap.b, arithmetic);
    // Symmetric: a a rho + 2 a b nu + b b mu (five multiplies, two multiply-adds); general:
    // ax ax + ay ay.
    ops.other += plan.symmetric ? 5 : 1;
    ops.fma += plan.symmetric ? 2 : 1;
  }
  for (const PlanSum& s : plan.outputs) ops += sum_operations(s, arithmetic);
  // Symmetric: x' = pa x + pb dx and its three siblings.
  if (plan.symmetric) {
    ops.other += 4;
    ops.fma += 4;
  }
  // The outputs: finite (x, y, dx, dy, transmittance), dx'^2 + dy'^2 < 1.
  ops.other += finite_test * 5 + 1;
  ops.fma += 1;
  return ops;
}

PlanOperations count_operations(const SumPlan& s, const PlanArithmetic& arithmetic) {
  PlanOperations ops;
  ops.other += static_cast<double>(s.plan.num_products());
  for (const PlanSum& sum : s.sums) ops += sum_operations(sum, arithmetic);
  return ops;
}

}  // namespace polyopt
