#include "compile/symmetric_form.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "compile/compiler.h"
#include "poly/trunc_poly.h"

namespace polyopt {

std::vector<std::array<int, 4>> invariant_exponents(int max_degree, bool spectral) {
  std::vector<std::array<int, 4>> exps;
  const int last = spectral ? max_degree : 0;
  for (int a = 0; 2 * a <= max_degree; ++a)
    for (int b = 0; 2 * (a + b) <= max_degree; ++b)
      for (int c = 0; 2 * (a + b + c) <= max_degree; ++c)
        for (int e = 0; e <= last && 2 * (a + b + c) + e <= max_degree; ++e) exps.push_back({a, b, c, e});
  return exps;
}

namespace {

/// A column of the least-squares matrix: its non-zero entries.
struct SparseColumn {
  std::vector<std::uint32_t> index;
  std::vector<double> value;
};

template <class Poly>
SparseColumn sparse_column(const Poly& p) {
  SparseColumn c;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p[i] != 0) {
      c.index.push_back(static_cast<std::uint32_t>(i));
      c.value.push_back(p[i]);
    }
  return c;
}

/// Least squares min |M c - t| over a fixed basis (the columns of M), by the normal equations:
/// M^T M is factorised once (LU with partial pivoting) and reused for every right-hand side.
class LeastSquares {
 public:
  LeastSquares(std::vector<SparseColumn> columns, std::size_t rows) : columns_(std::move(columns)), rows_(rows) {
    const std::size_t n = columns_.size();
    lu_.assign(n, std::vector<double>(n, 0.0));
    std::vector<double> dense(rows_, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t k = 0; k < columns_[i].index.size(); ++k) dense[columns_[i].index[k]] = columns_[i].value[k];
      for (std::size_t j = i; j < n; ++j) lu_[i][j] = lu_[j][i] = dot(columns_[j], dense);
      for (std::uint32_t r : columns_[i].index) dense[r] = 0;
    }
    pivot_.resize(n);
    ok_ = true;
    for (std::size_t k = 0; k < n; ++k) {
      std::size_t p = k;
      for (std::size_t i = k + 1; i < n; ++i)
        if (std::abs(lu_[i][k]) > std::abs(lu_[p][k])) p = i;
      pivot_[k] = p;
      if (!(std::abs(lu_[p][k]) > 1e-300)) {
        ok_ = false;
        return;
      }
      std::swap(lu_[k], lu_[p]);
      for (std::size_t i = k + 1; i < n; ++i) {
        const double f = lu_[i][k] /= lu_[k][k];
        if (f != 0)
          for (std::size_t j = k + 1; j < n; ++j) lu_[i][j] -= f * lu_[k][j];
      }
    }
  }

  /// The coefficients for `target` (dense, rows() long); false when the basis is singular.
  bool solve(const std::vector<double>& target, std::vector<double>& c) const {
    if (!ok_) return false;
    const std::size_t n = columns_.size();
    c.assign(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) c[i] = dot(columns_[i], target);
    for (std::size_t k = 0; k < n; ++k) std::swap(c[k], c[pivot_[k]]);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < i; ++j) c[i] -= lu_[i][j] * c[j];
    for (std::size_t i = n; i-- > 0;) {
      for (std::size_t j = i + 1; j < n; ++j) c[i] -= lu_[i][j] * c[j];
      c[i] /= lu_[i][i];
    }
    return true;
  }

  /// Whether sum_i c_i column_i equals `target` to round-off of its largest coefficient.
  static bool reproduces(const std::vector<SparseColumn>& columns, const std::vector<double>& c,
                         const std::vector<double>& target) {
    double scale = 0;
    for (double v : target) scale = std::max(scale, std::abs(v));
    std::vector<double> r(target.size(), 0.0);
    for (std::size_t i = 0; i < columns.size(); ++i)
      for (std::size_t k = 0; k < columns[i].index.size(); ++k) r[columns[i].index[k]] += c[i] * columns[i].value[k];
    for (std::size_t j = 0; j < r.size(); ++j)
      if (std::abs(r[j] - target[j]) > 1e-12 * (scale + 1e-300)) return false;
    return true;
  }
  const std::vector<SparseColumn>& columns() const { return columns_; }

 private:
  static double dot(const SparseColumn& c, const std::vector<double>& dense) {
    double s = 0;
    for (std::size_t k = 0; k < c.index.size(); ++k) s += c.value[k] * dense[c.index[k]];
    return s;
  }
  std::vector<SparseColumn> columns_;
  std::size_t rows_;
  std::vector<std::vector<double>> lu_;
  std::vector<std::size_t> pivot_;
  bool ok_ = false;
};

template <int N>
class Decomposer {
 public:
  using Poly = TruncPoly<double, N>;
  /// `position_scale`: the size of the ray positions (mm), so that coefficients are compared by
  /// what they contribute over the lens rather than by their raw size.
  Decomposer(int degree, double position_scale) : degree_(degree) {
    // Row weights: each monomial's magnitude at the edge of the domain (positions at the scale,
    // direction cosines at 1, the wavelength at 150 nm from lambda0).
    const auto& idx = MonomialIndex::get(N, degree);
    weight_.resize(idx.size());
    const double scale[5] = {position_scale, position_scale, 1.0, 1.0, 150.0};
    for (std::size_t i = 0; i < idx.size(); ++i) {
      double w = 1;
      for (int v = 0; v < N; ++v) w *= std::pow(scale[v], idx.exponents(i)[v]);
      weight_[i] = w;
    }
    const Poly x = Poly::variable(0, degree), y = Poly::variable(1, degree);
    const Poly dx = Poly::variable(2, degree), dy = Poly::variable(3, degree);
    invariants_ = {x * x + y * y, dx * dx + dy * dy, x * dx + y * dy};
    if (N == 5) invariants_.push_back(Poly::variable(4, degree));
    const std::size_t rows = MonomialIndex::count(N, degree);
    // Vector outputs: a (x, y) + b (dx, dy), with a and b of degree <= degree - 1.
    std::vector<Poly> polys;
    basis(degree - 1, pair_exps_, polys);
    std::vector<SparseColumn> cx, cy;
    for (int which = 0; which < 2; ++which)
      for (const Poly& m : polys) {
        cx.push_back(weighted(m * (which == 0 ? x : dx)));
        cy.push_back(weighted(m * (which == 0 ? y : dy)));
      }
    pair_x_ = std::make_unique<LeastSquares>(std::move(cx), rows);
    pair_y_columns_ = std::move(cy);
    // Scalar outputs, of degree <= degree.
    polys.clear();
    basis(degree, scalar_exps_, polys);
    std::vector<SparseColumn> cs;
    for (const Poly& m : polys) cs.push_back(weighted(m));
    scalar_ = std::make_unique<LeastSquares>(std::move(cs), rows);
  }

  /// (fx, fy) = a (x, y) + b (dx, dy); nothing when it does not hold to round-off.
  std::optional<RadialPair> pair(const SparsePoly& fx, const SparsePoly& fy) const {
    const std::vector<double> tx = dense(fx), ty = dense(fy);
    std::vector<double> c;
    if (!pair_x_->solve(tx, c)) return std::nullopt;
    // Both components must come out exactly: x from (x, dx), y from (y, dy).
    if (!LeastSquares::reproduces(pair_x_->columns(), c, tx) || !LeastSquares::reproduces(pair_y_columns_, c, ty))
      return std::nullopt;
    const std::size_t k = pair_exps_.size();
    const std::vector<double> ca(c.begin(), c.begin() + k), cb(c.begin() + k, c.end());
    return RadialPair{sparse(pair_exps_, ca), sparse(pair_exps_, cb)};
  }

  std::optional<SparsePoly> scalar(const SparsePoly& f) const {
    const std::vector<double> t = dense(f);
    std::vector<double> c;
    if (!scalar_->solve(t, c) || !LeastSquares::reproduces(scalar_->columns(), c, t)) return std::nullopt;
    return sparse(scalar_exps_, c);
  }

 private:
  /// The invariant monomials of invariant_exponents(), as polynomials in the ray's variables.
  void basis(int max_degree, std::vector<std::array<int, 4>>& exps, std::vector<Poly>& polys) const {
    for (const std::array<int, 4>& ex : invariant_exponents(max_degree, N == 5)) {
      Poly m = Poly::constant(1.0, degree_);
      for (std::size_t i = 0; i < invariants_.size(); ++i)
        if (ex[i]) m = m * pow(invariants_[i], ex[i]);
      exps.push_back(ex);
      polys.push_back(m);
    }
  }

  std::vector<double> dense(const SparsePoly& p) const {
    Poly q = Poly::zero(degree_);
    for (std::size_t t = 0; t < p.num_terms(); ++t) {
      PolyTerm<double, N> term;
      term.coefficient = p.coefficients[t];
      for (int v = 0; v < N; ++v) term.exponents[v] = p.term_exponents(t)[v];
      q.add(term);
    }
    std::vector<double> d(q.data(), q.data() + q.size());
    for (std::size_t i = 0; i < d.size(); ++i) d[i] *= weight_[i];
    return d;
  }

  SparseColumn weighted(const Poly& p) const {
    SparseColumn c = sparse_column(p);
    for (std::size_t k = 0; k < c.index.size(); ++k) c.value[k] *= weight_[c.index[k]];
    return c;
  }

  // Only exact zeros are dropped: the coefficients are of monomials of very different sizes (mm^k),
  // so no threshold on their magnitude means the same for all of them.
  SparsePoly sparse(const std::vector<std::array<int, 4>>& exps, const std::vector<double>& c) const {
    const int ni = static_cast<int>(invariants_.size());
    SparsePoly s;
    s.num_vars = ni;
    for (std::size_t k = 0; k < exps.size(); ++k) {
      if (c[k] == 0) continue;
      s.coefficients.push_back(c[k]);
      for (int i = 0; i < ni; ++i) s.exponents.push_back(static_cast<std::uint8_t>(exps[k][i]));
    }
    return s;
  }

  int degree_;
  std::vector<double> weight_;
  std::vector<Poly> invariants_;
  std::vector<std::array<int, 4>> pair_exps_, scalar_exps_;
  std::unique_ptr<LeastSquares> pair_x_, scalar_;
  std::vector<SparseColumn> pair_y_columns_;
};

template <int N>
std::optional<SymmetricForm> find_with(const CompiledLens& c) {
  double position_scale = 1;
  for (const Aperture& a : c.apertures) position_scale = std::max(position_scale, a.radius);
  const Decomposer<N> d(c.degree, position_scale);
  SymmetricForm form;
  form.num_invariants = N == 5 ? 4 : 3;
  auto position = d.pair(c.main[0], c.main[1]);
  auto direction = d.pair(c.main[2], c.main[3]);
  auto transmittance = d.scalar(c.modulation);
  if (!position || !direction || !transmittance) return std::nullopt;
  form.position = *position;
  form.direction = *direction;
  form.transmittance = *transmittance;
  for (const Aperture& a : c.apertures) {
    auto p = d.pair(a.x, a.y);
    if (!p) return std::nullopt;
    form.apertures.push_back(*p);
  }
  return form;
}

}  // namespace

std::optional<SymmetricForm> find_symmetric_form(const CompiledLens& compiled) {
  // Cheap rejection first: a symmetric x' has no term even in (x, dx) jointly... any term of x'
  // must have odd total degree in (x, dx) and even in (y, dy).
  for (const SparsePoly* p : {&compiled.main[0], &compiled.main[2]})
    for (std::size_t t = 0; t < p->num_terms(); ++t) {
      const std::uint8_t* e = p->term_exponents(t);
      if ((e[0] + e[2]) % 2 != 1 || (e[1] + e[3]) % 2 != 0) return std::nullopt;
    }
  return compiled.num_vars == 5 ? find_with<5>(compiled) : find_with<4>(compiled);
}

namespace {

template <int N>
void expand_with(const SymmetricForm& form, CompiledLens& c) {
  using Poly = TruncPoly<double, N>;
  const int D = c.degree;
  const Poly x = Poly::variable(0, D), y = Poly::variable(1, D), dx = Poly::variable(2, D), dy = Poly::variable(3, D);
  std::vector<Poly> invariants = {x * x + y * y, dx * dx + dy * dy, x * dx + y * dy};
  if (N == 5) invariants.push_back(Poly::variable(4, D));
  // An invariant polynomial as a polynomial in the ray's variables.
  auto expand = [&](const SparsePoly& p) {
    Poly r = Poly::zero(D);
    for (std::size_t t = 0; t < p.num_terms(); ++t) {
      Poly m = Poly::constant(p.coefficients[t], D);
      for (int i = 0; i < p.num_vars; ++i)
        if (p.term_exponents(t)[i]) m = m * pow(invariants[i], p.term_exponents(t)[i]);
      r += m;
    }
    return r;
  };
  auto pair = [&](const RadialPair& rp, SparsePoly& fx, SparsePoly& fy) {
    const Poly a = expand(rp.a), b = expand(rp.b);
    fx = SparsePoly::from(a * x + b * dx);
    fy = SparsePoly::from(a * y + b * dy);
  };
  pair(form.position, c.main[0], c.main[1]);
  pair(form.direction, c.main[2], c.main[3]);
  c.modulation = SparsePoly::from(expand(form.transmittance));
  for (std::size_t i = 0; i < c.apertures.size() && i < form.apertures.size(); ++i)
    pair(form.apertures[i], c.apertures[i].x, c.apertures[i].y);
}

}  // namespace

void expand_symmetric_form(const SymmetricForm& form, CompiledLens& compiled) {
  if (compiled.num_vars == 5)
    expand_with<5>(form, compiled);
  else
    expand_with<4>(form, compiled);
  compiled.symmetric = form;
}

}  // namespace polyopt
