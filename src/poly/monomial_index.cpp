#include "poly/monomial_index.h"

#include <cassert>
#include <map>
#include <memory>
#include <mutex>

#include "base/binomial.h"

namespace polyopt {
namespace {

std::mutex& index_mutex() {
  static std::mutex m;
  return m;
}

}  // namespace

std::size_t MonomialIndex::count(int nvars, int d) {
  if (d < 0) return 0;
  return binomial<std::size_t>(nvars + d, nvars);
}

const MonomialIndex& MonomialIndex::get(int nvars, int degree) {
  assert(nvars >= 1 && nvars <= kMaxVars && degree >= 0 && degree <= kMaxDegree);
  static std::map<std::pair<int, int>, std::unique_ptr<MonomialIndex>> cache;
  std::lock_guard<std::mutex> lock(index_mutex());
  auto& slot = cache[{nvars, degree}];
  if (!slot) slot.reset(new MonomialIndex(nvars, degree));
  if (!slot->products_built_) slot->build_products();
  return *slot;
}

MonomialIndex::MonomialIndex(int nvars, int degree) : nvars_(nvars), degree_(degree) {
  // Enumerate degree by degree, each in descending lexicographic order of the exponents.
  std::vector<int> e(nvars, 0);
  for (int d = 0; d <= degree; ++d) {
    // First monomial of degree d: x0^d.
    std::fill(e.begin(), e.end(), 0);
    e[0] = d;
    while (true) {
      for (int v = 0; v < nvars; ++v) exponents_.push_back(static_cast<std::uint8_t>(e[v]));
      degree_of_.push_back(static_cast<std::uint8_t>(d));
      // Next in descending lex order: find the last variable before the end with e > 0,
      // move one unit to its right neighbour and gather the tail there.
      int k = nvars - 2;
      while (k >= 0 && e[k] == 0) --k;
      if (k < 0) break;
      const int tail = e[nvars - 1];
      e[nvars - 1] = 0;
      e[k] -= 1;
      e[k + 1] = tail + 1;
    }
    count_by_degree_.push_back(degree_of_.size());
  }
  const std::size_t n = degree_of_.size();
  parent_.assign(n, 0);
  parent_var_.assign(n, 0);
  for (std::size_t i = 1; i < n; ++i) {
    int p[kMaxVars] = {};
    int last = 0;
    for (int v = 0; v < nvars; ++v) {
      p[v] = exponents_[i * nvars + v];
      if (p[v] > 0) last = v;
    }
    p[last] -= 1;
    parent_[i] = static_cast<std::uint32_t>(index_of(p));
    parent_var_[i] = static_cast<std::uint8_t>(last);
  }
}

std::size_t MonomialIndex::count_up_to(int d) const {
  if (d < 0) return 0;
  if (d > degree_) d = degree_;
  return count_by_degree_[d];
}

std::size_t MonomialIndex::index_of(const int* e) const {
  int d = 0;
  for (int v = 0; v < nvars_; ++v) d += e[v];
  assert(d <= degree_);
  // Rank within degree d: for each variable k, the monomials sharing the prefix e_0..e_{k-1}
  // but with a larger e_k come first; there are count(nvars - k - 1, r_k - e_k - 1) of them.
  std::size_t rank = d == 0 ? 0 : count_by_degree_[d - 1];
  int remaining = d;
  for (int k = 0; k + 1 < nvars_; ++k) {
    const int above = remaining - e[k] - 1;
    if (above >= 0) rank += count(nvars_ - k - 1, above);
    remaining -= e[k];
  }
  return rank;
}

void MonomialIndex::build_products() const {
  const std::size_t n = size();
  product_offsets_.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    product_offsets_[i + 1] = product_offsets_[i] + count_up_to(degree_ - degree_of_[i]);
  products_.resize(product_offsets_[n]);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t* row = &products_[product_offsets_[i]];
    const std::size_t len = product_offsets_[i + 1] - product_offsets_[i];
    int e[kMaxVars];
    for (std::size_t j = 0; j < len; ++j) {
      for (int v = 0; v < nvars_; ++v) e[v] = exponents_[i * nvars_ + v] + exponents_[j * nvars_ + v];
      row[j] = static_cast<std::uint32_t>(index_of(e));
    }
  }
  products_built_ = true;
}

const std::uint32_t* MonomialIndex::product_row(std::size_t i) const { return &products_[product_offsets_[i]]; }

}  // namespace polyopt
