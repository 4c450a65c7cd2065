#include "optics/ghost.h"

#include <algorithm>

#include <fmt/format.h>

#include "base/error.h"

namespace polyopt {

namespace {

bool same_medium(const OpticalMaterial& a, const OpticalMaterial& b) {
  return a.name() == b.name() && a.maker() == b.maker() && a.formula() == b.formula() &&
         a.coefficients() == b.coefficients();
}

std::string lens_where(const Lens& lens) { return lens.source.empty() ? lens.name : lens.source; }

}  // namespace

bool is_ghost_interface(const Lens& lens, std::size_t i) {
  const Surface& s = lens.surfaces.at(i);
  return !s.stop && !s.reflect && !same_medium(lens.medium_before(i), s.material);
}

std::vector<GhostPath> ghost_paths(const Lens& lens) {
  if (std::any_of(lens.surfaces.begin(), lens.surfaces.end(), [](const Surface& s) { return s.reflect; }))
    throw Error(lens_where(lens),
                "ghosts: the lens has mirrors; only lenses without mirrors have their ghosts enumerated");
  std::vector<GhostPath> paths;
  for (std::size_t j = 0; j < lens.surfaces.size(); ++j) {
    if (!is_ghost_interface(lens, j)) continue;
    for (std::size_t i = 0; i < j; ++i)
      if (is_ghost_interface(lens, i)) paths.push_back({static_cast<int>(j), static_cast<int>(i)});
  }
  return paths;
}

Lens ghost_lens(const Lens& lens, const GhostPath& path) {
  const int n = static_cast<int>(lens.surfaces.size());
  const int j = path.first, i = path.second;
  if (!(0 <= i && i < j && j < n) || !is_ghost_interface(lens, static_cast<std::size_t>(i)) ||
      !is_ghost_interface(lens, static_cast<std::size_t>(j)) ||
      std::any_of(lens.surfaces.begin(), lens.surfaces.end(), [](const Surface& s) { return s.reflect; }))
    throw Error(lens_where(lens), fmt::format("ghost [{}, {}] is not a two-reflection path of the lens", j, i));
  const auto& original = lens.surfaces;
  Lens g = lens;
  g.name = fmt::format("{} ghost {}-{}", lens.name, j, i);
  g.surfaces.clear();
  // The index in g of the first visit of each original surface, for the limiting rim.
  std::vector<int> first_visit(original.size(), -1);
  auto add = [&](int k, Surface s) {
    if (first_visit[k] < 0) first_visit[k] = static_cast<int>(g.surfaces.size());
    g.surfaces.push_back(std::move(s));
  };
  auto reversed_coating = [](Surface& s) { std::reverse(s.coating.layers.begin(), s.coating.layers.end()); };

  // Toward the image, up to j.
  for (int k = 0; k < j; ++k) add(k, original[k]);
  // j reflects part of the light back into the medium before it.
  Surface at_j = original[j];
  at_j.reflect = true;
  at_j.far_side = original[j].material;
  at_j.material = lens.medium_before(j);
  at_j.thickness = -original[j - 1].thickness;
  add(j, at_j);
  // Back toward the object through j-1 .. i+1: each surface's medium after (in the travel
  // direction) is the one before it, and the step to the next is the gap before it, negated.
  for (int k = j - 1; k > i; --k) {
    Surface back = original[k];
    back.material = lens.medium_before(k);
    back.thickness = -original[k - 1].thickness;
    reversed_coating(back);
    add(k, back);
  }
  // i reflects part of it toward the image again, against the medium before i.
  Surface at_i = original[i];
  at_i.reflect = true;
  at_i.far_side = lens.medium_before(i);
  at_i.material = original[i].material;
  reversed_coating(at_i);
  add(i, at_i);
  // And on through i+1 .. the last surface to the image.
  for (int k = i + 1; k < n; ++k) add(k, original[k]);
  if (lens.limiting_rim >= 0) g.limiting_rim = first_visit[lens.limiting_rim];
  return g;
}

}  // namespace polyopt
