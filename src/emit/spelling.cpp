#include "emit/spelling.h"

#include <fmt/format.h>

#include <cmath>

#include "base/error.h"
#include "base/suggest.h"

namespace polyopt {
namespace {

// The whole difference between the targets. The batch entry is the only structural one: a GPU
// gives each ray a thread (its index from the launch), C loops over the rays itself.
const Spelling kSpellings[] = {
    {Target::opencl, "opencl", "OpenCL C 1.2", "static inline", "static inline", "__global ", "", "__kernel void",
     "  const size_t i = get_global_id(0);\n  if (n_rays <= 0 || i >= (size_t)n_rays) return;", ""},
    {Target::cuda, "cuda", "CUDA C++", "__host__ __device__ __forceinline__", "__host__ __device__ __forceinline__", "",
     "__restrict__ ", "static __global__ void",
     "  const long long i = (long long)blockIdx.x * blockDim.x + threadIdx.x;\n  if (n_rays <= 0 || i >= (long "
     "long)n_rays) return;",
     ""},
    {Target::c, "c", "C99", "", "static inline", "", "{P}_RESTRICT ", "void",
     "  long long i;\n  for (i = 0; i < n_rays; ++i) {", "  }"},
};

const char* const kVariableNames[5] = {"x", "y", "dx", "dy", "dl"};
/// The variables of the rotationally symmetric form (compile/symmetric_form.h).
const char* const kInvariantNames[4] = {"rho", "mu", "nu", "dl"};

}  // namespace

const Spelling& spelling_of(Target target) {
  for (const Spelling& s : kSpellings)
    if (s.target == target) return s;
  return kSpellings[0];
}

std::string restrict_of(const Spelling& spelling, const std::string& P) {
  std::string pattern = spelling.restrict_pointer;
  for (std::size_t at = pattern.find("{P}"); at != std::string::npos; at = pattern.find("{P}", at + P.size()))
    pattern.replace(at, 3, P);
  return pattern;
}

Target parse_target(const std::string& name, const std::string& where) {
  std::vector<std::string> names;
  for (const Spelling& s : kSpellings) {
    if (name == s.name) return s.target;
    names.push_back(s.name);
  }
  names.push_back("all");
  throw Error(where, fmt::format("unknown target '{}': use opencl, cuda, c or all{}", name, did_you_mean(name, names)));
}

std::vector<Target> parse_targets(const std::string& list, const std::string& where) {
  std::vector<bool> wanted(std::size(kSpellings), false);
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, comma - start);
    if (name == "all")
      wanted.assign(wanted.size(), true);
    else
      wanted[static_cast<std::size_t>(parse_target(name, where))] = true;
    start = comma + 1;
  }
  std::vector<Target> targets;
  for (std::size_t k = 0; k < wanted.size(); ++k)
    if (wanted[k]) targets.push_back(kSpellings[k].target);
  return targets;
}

std::string number_literal(double v) {
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

Source::Source(std::string macro, const EvalPlan& plan) : macro_(std::move(macro)), plan_(plan) {}

std::string Source::literal(double v) const { return fmt::format("{}_LITERAL({})", macro_, number_literal(v)); }

std::string Source::slot_name(std::size_t i) const {
  const PlanMonomial& m = plan_.monomials[i];
  const char* const* names = plan_.symmetric ? kInvariantNames : kVariableNames;
  if (i == 0) return "1";
  if (i < plan_.first_product()) return names[m.var];
  std::string name = plan_.symmetric ? "s" : "m";
  for (int v = 0; v < plan_.slot_vars; ++v) name += fmt::format("_{}", m.exponents[v]);
  return name;
}

std::string Source::sum(const PlanSum& s, const std::string& indent) const {
  std::vector<std::string> terms;
  for (std::size_t t = 0; t < s.slot.size(); ++t) {
    const double c = s.coefficient[t];
    std::string term = literal(std::fabs(c));
    if (s.slot[t] != 0) term += " * " + slot_name(s.slot[t]);
    terms.push_back((c < 0 ? "-" : "+") + term);
  }
  if (terms.empty()) return literal(0.0);
  auto chain = [&](std::size_t first, std::size_t step) {
    std::string out;
    for (std::size_t t = first; t < terms.size(); t += step) {
      const std::string& term = terms[t];
      if (out.empty())
        out += (term[0] == '-' ? "-" : "") + term.substr(1);
      else
        out += fmt::format("\n{}{} {}", indent, term[0], term.substr(1));
    }
    return out;
  };
  constexpr std::size_t kChains = kEmittedArithmetic.chains, kSplitAbove = kEmittedArithmetic.split_above;
  if (terms.size() <= kSplitAbove) return chain(0, 1);
  std::string out;
  for (std::size_t k = 0; k < kChains; ++k) {
    if (k) out += fmt::format("\n{}+ ", indent);
    out += "(" + chain(k, kChains) + ")";
  }
  return out;
}

}  // namespace polyopt
