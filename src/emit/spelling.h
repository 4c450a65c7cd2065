// How each emission target spells the same generated code: the one table that tells OpenCL C,
// CUDA and C99 apart. The emitter (emit/emitter.h) writes one plan (compile/eval_plan.h) through
// it, and so can any later generator of device functions (aperture sampling, ...): write the
// function once with Source and the spelling's qualifiers, and it exists for every target.
#pragma once

#include <string>
#include <vector>

#include "compile/eval_plan.h"

namespace polyopt {

enum class Target { opencl, cuda, c };

struct Spelling {
  Target target;
  const char* name;      ///< as on the command line: "opencl", "cuda", "c"
  const char* language;  ///< for the header comment
  /// Qualifiers of a generated function a renderer calls (PREFIX_trace, PREFIX_sample_aperture).
  /// OpenCL: static inline, so the kernel compiler inlines it and vectorises across work items;
  /// CUDA: callable from host and device code, always inlined; C: an ordinary external function
  /// (declared in NAME.h, defined in NAME.c).
  const char* entry;
  /// Qualifiers of the generated helpers that only generated code calls.
  const char* helper;
  /// Address space of a pointer to the ray buffers: OpenCL's __global, nothing elsewhere.
  const char* buffer_space;
  /// Between the pointee type and the name of a ray buffer pointer: restrict, spelled per target
  /// ("" for OpenCL, whose kernels have always been emitted without it); "{P}" stands for the
  /// upper-case prefix (C spells it with a macro, since C++ has no restrict keyword).
  const char* restrict_pointer;
  /// The first line of the batch entry (after its name and arguments), and the line that
  /// makes `i` the ray's index with `n_rays` rays; then the body, then `batch_close`.
  const char* batch_head;
  const char* batch_index;
  const char* batch_close;
};

/// The table's row for `target`.
const Spelling& spelling_of(Target target);
/// The target's restrict_pointer with "{P}" replaced by the upper-case prefix `P`.
std::string restrict_of(const Spelling& spelling, const std::string& P);
/// "opencl", "cuda" or "c" (case as given); throws Error naming `where` and the value otherwise,
/// with "did you mean".
Target parse_target(const std::string& name, const std::string& where);
/// "all" or a comma-separated list of target names: the targets, each once, in table order.
std::vector<Target> parse_targets(const std::string& list, const std::string& where);

/// How every target's generated code spells a plan's arithmetic (Source::sum, the finiteness
/// tests of the emitter), for count_operations.
inline constexpr PlanArithmetic kEmittedArithmetic{4, 8, false, true};

/// Writes expressions of the generated code: the real type, its literals, and a plan's sums.
class Source {
 public:
  /// `macro` is the upper-case prefix: the real type is MACRO_REAL, a literal MACRO_LITERAL(v).
  Source(std::string macro, const EvalPlan& plan);
  std::string real() const { return macro_ + "_REAL"; }
  std::string literal(double v) const;
  /// The name of slot `i` of the plan: 1, a variable (x, ..., or rho, ...), or a product
  /// m_e0_e1_... (s_... in the symmetric form).
  std::string slot_name(std::size_t i) const;
  /// The sum as coefficient * monomial terms; a long one split into four partial sums (terms
  /// 0, 4, 8, ... in the first, ...) so that consecutive terms do not wait on each other.
  std::string sum(const PlanSum& s, const std::string& indent) const;

 private:
  std::string macro_;
  const EvalPlan& plan_;
};

/// A double as the shortest literal that reads back exactly, always with a '.' or an exponent
/// so that a float suffix can be pasted onto it.
std::string number_literal(double v);

}  // namespace polyopt
