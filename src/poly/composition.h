// Composition of truncated polynomial systems: substituting one system's equations for the
// variables of another, truncated at the working degree. This is how element systems become the
// system of a whole lens (docs/poly-engine.md).
#pragma once

#include <algorithm>
#include <array>
#include <vector>

#include "poly/monomial_index.h"
#include "poly/trunc_poly_system.h"

namespace polyopt {

/// Substitutes the equations of `inner` (polynomials in NumIn variables) for the variables of
/// `p` (a polynomial in M variables): p(inner_0, ..., inner_{M-1}), truncated at the working
/// degree. Exact as a Taylor expansion when the inner equations have no constant terms.
template <class S, int NumIn, int M, class InnerPoly>
TruncPoly<S, NumIn> substitute(const TruncPoly<S, M>& p, const InnerPoly* inner) {
  using Poly = TruncPoly<S, NumIn>;
  int degree = std::max(p.degree(), 0);
  for (int v = 0; v < M; ++v)
    if (inner[v].degree() >= 0) degree = std::min(degree, inner[v].degree());
  if (p.degree() < 0) degree = inner[0].degree() >= 0 ? inner[0].degree() : 0;
  const auto& idx = MonomialIndex::get(M, std::max(p.degree(), 0));
  // Depth-first over the monomial tree (each monomial = its parent times one variable), keeping
  // only the current path of powers: every product is computed once, memory stays O(degree).
  // A subtree is visited only if some monomial in it has a non-zero coefficient.
  const std::size_t n = p.size();
  std::vector<char> needed(n, 0);
  for (std::size_t i = n; i-- > 0;) {
    if (p[i] != S(0)) needed[i] = 1;
    if (needed[i] && i > 0) needed[idx.parent(i)] = 1;
  }
  Poly result = Poly::constant(p[0], degree);
  if (n == 1) return result;
  std::array<Poly, M> factors;
  for (int v = 0; v < M; ++v) factors[v] = inner[v].truncated(degree);
  std::vector<Poly> stack(static_cast<std::size_t>(idx.degree()) + 1);
  stack[0] = Poly::constant(S(1), degree);
  int e[kMaxVars] = {};
  // Iterative DFS: visit(m, depth) tries children m * x_v for v >= last variable of m.
  struct Frame {
    int last_var;
    int next_var;
  };
  std::vector<Frame> frames;
  frames.push_back({0, 0});
  while (!frames.empty()) {
    Frame& f = frames.back();
    const int depth = static_cast<int>(frames.size()) - 1;
    if (f.next_var >= M || depth >= idx.degree()) {
      if (depth > 0) e[f.last_var] -= 1;
      frames.pop_back();
      continue;
    }
    const int v = f.next_var++;
    e[v] += 1;
    const std::size_t child = idx.index_of(e);
    if (!needed[child]) {
      e[v] -= 1;
      continue;
    }
    Poly& power = stack[depth + 1];
    power = stack[depth] * factors[v];
    if (p[child] != S(0)) {
      Poly term = power;
      term *= p[child];
      result += term;
    }
    frames.push_back({v, v});
  }
  return result;
}

/// Composition, read left to right: (a >> b)(x) = b(a(x)), "apply a, then b".
template <class S, int I, int M, int O>
TruncPolySystem<S, I, O> operator>>(const TruncPolySystem<S, I, M>& a, const TruncPolySystem<S, M, O>& b) {
  TruncPolySystem<S, I, O> r;
  const TruncPoly<S, I>* inner = &a[0];
  for (int k = 0; k < O; ++k) r[k] = substitute<S, I, M>(b[k], inner);
  return r;
}

/// Composition with a scalar function of the ray (a modulation polynomial).
template <class S, int I, int M>
TruncPoly<S, I> operator>>(const TruncPolySystem<S, I, M>& a, const TruncPoly<S, M>& b) {
  return substitute<S, I, M>(b, &a[0]);
}

}  // namespace polyopt
