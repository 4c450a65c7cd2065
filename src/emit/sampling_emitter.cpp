#include "emit/sampling_emitter.h"

#include <fmt/format.h>

#include <cmath>
#include <functional>
#include <vector>

#include "compile/eval_plan.h"
#include "compile/sampling.h"
#include "emit/spelling.h"

namespace polyopt {
namespace {

/// A double as the shortest literal that reads back exactly, with a '.' or an
/// exponent so the float suffix of PU_LITERAL can be pasted onto it.
std::string literal(const std::string& macro, double v) {
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return fmt::format("{}_LITERAL({})", macro, s);
}

/// The polynomials a Newton step reads, in one shared monomial plan (compile/eval_plan.h):
/// every polynomial followed by its derivatives by the first `n_diff` plan variables (the
/// invariants rho, mu, nu, or the ray's x, y, dx, dy), so that the Jacobian costs only sums over
/// monomials computed once for the values too.
struct DifferentiatedSums {
  SumPlan sums;
  int n_diff = 0;
  /// Sum of polynomial k (derivative 0) or of its derivative by plan variable d - 1.
  const PlanSum& at(std::size_t k, int d) const { return sums.sums[k * (1 + n_diff) + d]; }
};

DifferentiatedSums differentiated_sums(const std::vector<const SparsePoly*>& polys, int slot_vars, bool symmetric) {
  DifferentiatedSums d;
  d.n_diff = symmetric ? 3 : 4;
  std::vector<SparsePoly> all;
  for (const SparsePoly* q : polys) {
    all.push_back(*q);
    for (int v = 0; v < d.n_diff; ++v) all.push_back(derivative(*q, v));
  }
  std::vector<const SparsePoly*> pointers;
  for (const SparsePoly& q : all) pointers.push_back(&q);
  d.sums = make_sum_plan(pointers, slot_vars, symmetric);
  return d;
}

/// What the sampler evaluates. Newton reads the sensor position (forward) and the stop
/// position, with their derivatives by the ray; the weight the direction's derivatives, once, at
/// the solution. In the rotationally symmetric form (compile/symmetric_form.h) each position is
/// a (x, y) + b (dx, dy) with a and b polynomials in the invariants, far fewer terms than the
/// ray's polynomials.
struct SamplerSystems {
  bool symmetric = false;
  int slot_vars = 4;
  DifferentiatedSums newton, direction;
};

SamplerSystems sampler_systems(const CompiledLens& lens, int stop, bool use_symmetry) {
  SamplerSystems s;
  s.symmetric = use_symmetry && lens.symmetric.has_value();
  s.slot_vars = s.symmetric ? lens.symmetric->num_invariants : lens.num_vars;
  std::vector<const SparsePoly*> newton, direction;
  if (s.symmetric) {
    const RadialPair& stop_pair = lens.symmetric->apertures[static_cast<std::size_t>(stop)];
    if (!lens.reverse) newton = {&lens.symmetric->position.a, &lens.symmetric->position.b};
    newton.insert(newton.end(), {&stop_pair.a, &stop_pair.b});
    direction = {&lens.symmetric->direction.a, &lens.symmetric->direction.b};
  } else {
    if (!lens.reverse) newton = {&lens.main[0], &lens.main[1]};
    newton.insert(newton.end(), {&lens.apertures[stop].x, &lens.apertures[stop].y});
    direction = {&lens.main[2], &lens.main[3]};
  }
  s.newton = differentiated_sums(newton, s.slot_vars, s.symmetric);
  s.direction = differentiated_sums(direction, s.slot_vars, s.symmetric);
  return s;
}

/// The operations of one system function as emitted: the invariants (symmetric) and dl where
/// used, the products and sums, and per position the chain rule of _sample_pair: the gradients
/// of a and b (8 x (two multiplies and a multiply-add)), the position (2 x (a multiply and a
/// multiply-add)), its derivatives (8 x the same) and the 4 additions of a and b.
PlanOperations system_operations(const DifferentiatedSums& d, bool symmetric, int num_vars) {
  PlanOperations ops = count_operations(d.sums, kEmittedArithmetic);
  const EvalPlan& plan = d.sums.plan;
  if (symmetric)
    for (int v = 0; v < 3; ++v)
      if (plan.monomials[static_cast<std::size_t>(1 + v)].used) {
        ops.other += 1;
        ops.fma += 1;
      }
  if (num_vars == 5 && plan.monomials[static_cast<std::size_t>(plan.slot_vars)].used) ops.other += 1;
  if (symmetric) {
    const double positions = static_cast<double>(d.sums.sums.size() / (1 + static_cast<std::size_t>(d.n_diff)) / 2);
    ops.fma += positions * (8 + 2 + 8);
    ops.other += positions * (16 + 2 + 8 + 4);
  }
  return ops;
}

}  // namespace

std::string emit_sampling_opencl(const CompiledLens& lens, const std::string& p, const std::string& P,
                                 bool use_symmetry) {
  return emit_sampling(lens, spelling_of(Target::opencl), p, P, use_symmetry);
}

std::string sampling_declarations(const CompiledLens& lens, const Spelling& spelling, const std::string& p,
                                  const std::string& P) {
  bool has_stop = false;
  for (const Aperture& a : lens.apertures) has_stop = has_stop || a.stop;
  if (!has_stop) return "";
  const std::string R = P + "_REAL", restrict = restrict_of(spelling, P);
  return fmt::format(
      "int {0}_sample_aperture_status(const {1} sensor[2], const {1} stop[2], "
      "{1} lambda_nm, {1} stop_scale,\n"
      "                              {1} ray[4], {1}* weight, int* iterations);\n"
      "int {0}_sample_aperture(const {1} sensor[2], const {1} stop[2], {1} "
      "lambda_nm, {1} ray[4], {1}* weight);\n"
      "{2} {0}_sample_rays(const {1}* {3}points, {1}* {3}out, int n_rays, {1} "
      "stop_scale);\n",
      p, R, spelling.batch_head, restrict);
}

std::string emit_sampling(const CompiledLens& lens, const Spelling& spelling, const std::string& p,
                          const std::string& P, bool use_symmetry) {
  int stop = -1;
  for (std::size_t a = 0; a < lens.apertures.size(); ++a)
    if (lens.apertures[a].stop) stop = static_cast<int>(a);
  if (stop < 0) return "// No aperture stop among the compiled apertures: no " + p + "_sample_aperture.\n";

  const std::string R = P + "_REAL";
  auto L = [&](double v) { return literal(P, v); };
  const int nv = lens.num_vars;
  // The solver's helpers inlined where the kernel compiler allows forcing it: PoCL otherwise
  // keeps them as calls that pass the Jacobian through memory.
  const std::string helper = spelling.target == Target::opencl
                                 ? std::string(spelling.helper) + " __attribute__((always_inline))"
                                 : spelling.helper;
  const bool forward = !lens.reverse;
  const int n = forward ? 4 : 2;      // unknowns
  const int first = forward ? 0 : 2;  // the first unknown input variable
  const int n_f = n;                  // positions Newton matches: forward sensor x, y and stop x, y
  const SamplerSystems systems = sampler_systems(lens, stop, use_symmetry);
  const bool symmetric = systems.symmetric;
  const int slot_vars = systems.slot_vars;
  const DifferentiatedSums& newton_sums = systems.newton;
  const DifferentiatedSums& direction_sums = systems.direction;

  std::string out;
  auto line = [&out](const std::string& s) {
    out += s;
    out += '\n';
  };
  // The fit's pupil position (in[0], in[1], stretched toward its rim where the fit is) back to
  // the ray's on the first-vertex plane, ray_in[2], ray_in[3] and to_pupil already the ray's.
  auto pupil_to_ray = [&](const std::string& T, const std::string& indent) {
    const InputVariables& v = lens.input;
    std::string k;
    if (v.stretched()) {
      line(fmt::format("{}// Unstretched first (InputVariables): t = |(x, y)|^2 / a^2, a = {} mm, b = {}.", indent,
                       v.rim_mm, v.rim_stretch));
      line(fmt::format("{}const {} rim_k = sqrt(fmax({} - {} * (in[0] * in[0] + in[1] * in[1]), {}));", indent, T,
                       L(1 + v.rim_stretch), L(v.rim_stretch / (v.rim_mm * v.rim_mm)), L(0.0)));
      k = "rim_k * ";
    }
    line(fmt::format("{}ray_in[0] = {}in[0] - to_pupil * ray_in[2];", indent, k));
    line(fmt::format("{}ray_in[1] = {}in[1] - to_pupil * ray_in[3];", indent, k));
  };
  line("");
  line("// ---- Aperture sampling (polyopt docs/sampling.md) ----");
  line(
      fmt::format("// {}_sample_aperture: the ray from a sensor point through "
                  "a stop point (a fraction of the",
                  p));
  line(
      fmt::format("// stop radius {} mm times stop_scale), by damped Newton "
                  "({} x {}) on the polynomials and their",
                  fmt::format("{}", lens.apertures[stop].radius), n, n));
  line(
      "// derivatives, from the paraxial guess (the solution of the linear "
      "part); the weight is");
  line(
      "// pi * T * |det d(dx, dy at the sensor)/d(u, v)|, so uniform stop "
      "points estimate the irradiance.");
  line(fmt::format("#ifndef {}_SAMPLE_TOLERANCE", P));
  line(
      fmt::format("#define {}_SAMPLE_TOLERANCE (sizeof({}) == 8 ? {} : {})  "
                  "// mm, on every residual",
                  P, R, L(1e-8), L(2e-5)));
  line("#endif");
  line("");

  // The positions and their derivatives by the ray at one input, every monomial computed once.
  // R: the real type (P_REAL, or P_REALV for the lanes form); the functions of the lanes form
  // have the same text on vectors and the suffix "_lanes".
  auto system_function = [&](const std::string& name, const DifferentiatedSums& d, int n_out, const std::string& what,
                             const std::string& T, const std::string& suffix) {
    const EvalPlan& plan = d.sums.plan;
    const Source src(P, plan);
    line(fmt::format("// {}", what));
    line(fmt::format("{} void {}_{}{}(const {} in[5], {} f[{}], {} df[{}][4]) {{", helper, p, name, suffix, T, T,
                     n_out, T, n_out));
    auto used = [&](int v) { return plan.monomials[static_cast<std::size_t>(1 + v)].used; };
    static const char* const kRay[4] = {"x", "y", "dx", "dy"};
    if (symmetric) {
      if (used(0) || used(1) || used(2))
        line(fmt::format("  const {} x = in[0], y = in[1], dx = in[2], dy = in[3];", T));
      static const char* const kInvariants[3] = {"rho = x * x + y * y", "mu = dx * dx + dy * dy",
                                                 "nu = x * dx + y * dy"};
      for (int v = 0; v < 3; ++v)
        if (used(v)) line(fmt::format("  const {} {};", T, kInvariants[v]));
    } else {
      for (int v = 0; v < 4; ++v)
        if (used(v)) line(fmt::format("  const {} {} = in[{}];", T, kRay[v], v));
    }
    if (nv == 5 && used(slot_vars - 1)) line(fmt::format("  const {} dl = in[4] - {};", T, L(lens.wavelength_nm)));
    for (std::size_t i = plan.first_product(); i < plan.monomials.size(); ++i)
      line(fmt::format("  const {} {} = {} * {};", T, src.slot_name(i), src.slot_name(plan.monomials[i].parent),
                       src.slot_name(1 + plan.monomials[i].var)));
    if (symmetric) {
      // Polynomials 2k and 2k + 1 are the a and b of position k.
      for (int k = 0; k < n_out / 2; ++k) {
        line(fmt::format("  {{  // position {}: a (x, y) + b (dx, dy); a and b with d/drho, d/dmu, d/dnu", k));
        for (int ab = 0; ab < 2; ++ab) {
          line(fmt::format("    const {} {}[4] = {{", T, ab ? "b" : "a"));
          for (int e = 0; e < 4; ++e)
            line(fmt::format("        {}{}", src.sum(d.at(static_cast<std::size_t>(2 * k + ab), e), "        "),
                             e < 3 ? "," : "};"));
        }
        line(fmt::format("    {}_sample_pair{}(in, a, b, &f[{}], &df[{}]);", p, suffix, 2 * k, 2 * k));
        line("  }");
      }
    } else {
      for (int k = 0; k < n_out; ++k) {
        line(fmt::format("  f[{}] = {};", k, src.sum(d.at(static_cast<std::size_t>(k), 0), "      ")));
        for (int v = 0; v < 4; ++v)
          line(fmt::format("  df[{}][{}] = {};", k, v, src.sum(d.at(static_cast<std::size_t>(k), 1 + v), "      ")));
      }
    }
    line("}");
    line("");
  };
  auto pair_function = [&](const std::string& T, const std::string& suffix) {
    line("// The position a (x, y) + b (dx, dy) and its derivatives by the ray (x, y, dx, dy): a and b");
    line("// ({value, d/drho, d/dmu, d/dnu}) depend on it through rho = x^2 + y^2, mu = dx^2 + dy^2 and");
    line("// nu = x dx + y dy (the chain rule).");
    line(fmt::format("{} void {}_sample_pair{}(const {} in[5], const {} a[4], const {} b[4], {} p[2], {} dp[2][4]) {{",
                     helper, p, suffix, T, T, T, T, T));
    line(fmt::format("  const {} x = in[0], y = in[1], dx = in[2], dy = in[3], two = {};", T, L(2.0)));
    line(
        fmt::format("  const {} ga[4] = {{two * x * a[1] + dx * a[3], two * y * a[1] + dy * a[3], "
                    "two * dx * a[2] + x * a[3], two * dy * a[2] + y * a[3]}};",
                    T));
    line(
        fmt::format("  const {} gb[4] = {{two * x * b[1] + dx * b[3], two * y * b[1] + dy * b[3], "
                    "two * dx * b[2] + x * b[3], two * dy * b[2] + y * b[3]}};",
                    T));
    line("  p[0] = a[0] * x + b[0] * dx;");
    line("  p[1] = a[0] * y + b[0] * dy;");
    line("  for (int v = 0; v < 4; ++v) {");
    line("    dp[0][v] = ga[v] * x + gb[v] * dx;");
    line("    dp[1][v] = ga[v] * y + gb[v] * dy;");
    line("  }");
    line("  dp[0][0] += a[0];");
    line("  dp[0][2] += b[0];");
    line("  dp[1][1] += a[0];");
    line("  dp[1][3] += b[0];");
    line("}");
    line("");
  };
  const std::string system_what =
      fmt::format("f = the {}stop position, df[k][v] = d f[k] / d in[v]{}.", forward ? "sensor and " : "",
                  symmetric ? " (the rotationally symmetric form)" : "");
  const std::string direction_what =
      "f = the direction at the sensor, df its derivatives by the ray: the weight's Jacobian.";
  if (symmetric) pair_function(R, "");
  system_function("sample_system", newton_sums, n_f, system_what, R, "");
  if (forward) system_function("sample_direction", direction_sums, 2, direction_what, R, "");

  // Forward, Newton starts from the axis ray: there the residual and the Jacobian are the
  // polynomials' constant and linear terms (functions of the wavelength only).
  std::function<void(const std::string&, const std::string&)> linear_function;
  if (forward) {
    std::vector<const SparsePoly*> linear = {&lens.main[0], &lens.main[1], &lens.apertures[stop].x,
                                             &lens.apertures[stop].y};
    line("// The positions and their derivatives at the axis ray, (x, y, dx, dy) = 0: the polynomials'");
    line("// terms of degree 0 and 1 in the ray (the paraxial system at this wavelength).");
    bool uses_dl = false;
    auto at_axis = [&](const SparsePoly& q, int var) {  // var -1: the constant terms
      std::string sum;
      for (std::size_t t = 0; t < q.num_terms(); ++t) {
        const std::uint8_t* e = q.term_exponents(t);
        const int degree = e[0] + e[1] + e[2] + e[3];
        if (q.coefficients[t] == 0 || degree != (var < 0 ? 0 : 1) || (var >= 0 && e[var] != 1)) continue;
        std::string term = L(std::fabs(q.coefficients[t]));
        for (int k = 0; k < (nv == 5 ? e[4] : 0); ++k) term += " * dl";
        uses_dl = uses_dl || (nv == 5 && e[4] > 0);
        sum += (sum.empty() ? (q.coefficients[t] < 0 ? "-" : "") : (q.coefficients[t] < 0 ? " - " : " + ")) + term;
      }
      return sum.empty() ? L(0.0) : sum;
    };
    std::string body;
    for (int k = 0; k < 4; ++k) {
      body += fmt::format("  f[{}] = {};\n", k, at_axis(*linear[static_cast<std::size_t>(k)], -1));
      for (int v = 0; v < 4; ++v)
        body += fmt::format("  df[{}][{}] = {};\n", k, v, at_axis(*linear[static_cast<std::size_t>(k)], v));
    }
    linear_function = [&, body, uses_dl](const std::string& T, const std::string& suffix) {
      line(fmt::format("{} void {}_sample_linear{}({} lambda_nm, {} f[4], {} df[4][4]) {{", helper, p, suffix, T, T, T));
      if (uses_dl)
        line(fmt::format("  const {} dl = lambda_nm - {};", T, L(lens.wavelength_nm)));
      else
        line("  (void)lambda_nm;");
      out += body;
      line("}");
      line("");
    };
    linear_function(R, "");
  }

  // Gaussian elimination with partial pivoting, written out for the size at hand: with
  // constant indices a and b stay in registers, and the row exchanges are selects, not
  // branches (a loop over a variable n with a swap was a third of the render's time).
  auto solve_function = [&](const std::string& name, int size, const std::vector<std::string>& rhs) {
    std::string args;
    for (const std::string& r : rhs) args += fmt::format(", {} {}[4]", R, r);
    line(fmt::format("{} int {}_{}({} a[4][4]{}) {{", helper, p, name, R, args));
    line("  int regular = 1;");
    for (int c = 0; c < size; ++c) {
      for (int r = c + 1; r < size; ++r) {
        line(fmt::format("  {{  // row {} up when its pivot is larger", r));
        line(fmt::format("    const int up = fabs(a[{}][{}]) > fabs(a[{}][{}]);", r, c, c, c));
        auto exchange = [&](const std::string& lo, const std::string& hi) {
          line(fmt::format("    {{ const {} t = {}; {} = up ? {} : t; {} = up ? t : {}; }}", R, lo, lo, hi, hi, hi));
        };
        for (int k = c; k < size; ++k) exchange(fmt::format("a[{}][{}]", c, k), fmt::format("a[{}][{}]", r, k));
        for (const std::string& v : rhs) exchange(fmt::format("{}[{}]", v, c), fmt::format("{}[{}]", v, r));
        line("  }");
      }
      line(fmt::format("  regular &= fabs(a[{0}][{0}]) > {1};", c, L(0.0)));
      // One division per pivot, its reciprocal reused (by the rows below and the back substitution).
      line(fmt::format("  const {} inverse{} = {} / a[{}][{}];", R, c, L(1.0), c, c));
      for (int r = c + 1; r < size; ++r) {
        line(fmt::format("  {{ const {} m = a[{}][{}] * inverse{};", R, r, c, c));
        for (int k = c + 1; k < size; ++k) line(fmt::format("    a[{0}][{1}] -= m * a[{2}][{1}];", r, k, c));
        for (const std::string& v : rhs) line(fmt::format("    {0}[{1}] -= m * {0}[{2}];", v, r, c));
        line("  }");
      }
    }
    for (int r = size - 1; r >= 0; --r)
      for (const std::string& v : rhs) {
        std::string e = fmt::format("  {}[{}] = ({}[{}]", v, r, v, r);
        for (int k = r + 1; k < size; ++k) e += fmt::format(" - a[{}][{}] * {}[{}]", r, k, v, k);
        line(e + fmt::format(") * inverse{};", r));
      }
    line("  return regular;");
    line("}");
    line("");
  };
  line(fmt::format("// Solves a x = b in place ({0} x {0}; b becomes x, a is overwritten); 0 when a is singular.", n));
  solve_function("sample_solve", n, {"b"});
  if (forward) {
    line("// The same for two right-hand sides (4 x 4): the weight's two columns of J^-1.");
    solve_function("sample_solve2", 4, {"b", "c"});
  }

  // Residual and Jacobian at the unknowns z.
  line("// The residual (sensor position - target, stop position - target) and its Jacobian at z.");
  line(fmt::format("{} void {}_sample_residual(const {} z[4], const {} sensor[2], const {} target[2], {} in[5],",
                   helper, p, R, R, R, R));
  line(fmt::format("                                      {} F[4], {} J[4][4]) {{", R, R));
  line(fmt::format("  {} f[{}], df[{}][4];", R, n_f, n_f));
  line(fmt::format("  for (int k = 0; k < 4; ++k) {{ F[k] = {0}; for (int v = 0; v < 4; ++v) J[k][v] = {0}; }}",
                   L(0.0)));
  if (forward)
    line("  for (int k = 0; k < 4; ++k) in[k] = z[k];");
  else
    line("  in[0] = sensor[0]; in[1] = sensor[1]; in[2] = z[0]; in[3] = z[1];");
  line(fmt::format("  {}_sample_system(in, f, df);", p));
  if (forward)
    line("  F[0] = f[0] - sensor[0]; F[1] = f[1] - sensor[1]; F[2] = f[2] - target[0]; F[3] = f[3] - target[1];");
  else
    line("  F[0] = f[0] - target[0]; F[1] = f[1] - target[1];");
  line(
      fmt::format("  for (int k = 0; k < {0}; ++k) for (int v = 0; v < {0}; ++v) J[k][v] = df[k][v + {1}];", n, first));
  line("}");
  line("");

  line(fmt::format("{} {} {}_sample_merit(const {} F[4]) {{", helper, R, p, R));
  line(fmt::format("  {} s = {};", R, L(0.0)));
  line(fmt::format("  for (int k = 0; k < {}; ++k) s += F[k] * F[k];", n));
  line("  return s;");
  line("}");
  line("");

  // The solver.
  const std::string entry = *spelling.entry ? std::string(spelling.entry) + " " : std::string();
  line(
      fmt::format("{}int {}_sample_aperture_status(const {} sensor[2], const {} "
                  "stop[2], {} lambda_nm, {} stop_scale,",
                  entry, p, R, R, R, R));
  line(
      fmt::format("                              {} ray[4], {}* weight, int* "
                  "iterations) {{",
                  R, R));
  line(fmt::format("  const {} nan_value = ({})NAN;", R, R));
  line("  ray[0] = ray[1] = ray[2] = ray[3] = nan_value;");
  line(fmt::format("  *weight = {};", L(0.0)));
  line("  *iterations = 0;");
  line(fmt::format("  const {} zero = {};", R, L(0.0)));
  line(
      "  if (!(sensor[0] - sensor[0] == zero && sensor[1] - sensor[1] == zero "
      "&& lambda_nm > zero &&");
  line(
      fmt::format("        stop[0] * stop[0] + stop[1] * stop[1] <= {} && "
                  "stop_scale > zero && stop_scale <= {}))",
                  L(1.0), L(1.0)));
  line("    return 3;");
  line(fmt::format("  const {} radius = {} * stop_scale;", R, L(lens.apertures[stop].radius)));
  line(fmt::format("  const {} target[2] = {{stop[0] * radius, stop[1] * radius}};", R));
  line(fmt::format("  {} in[5] = {{zero, zero, zero, zero, lambda_nm}};", R));
  line(fmt::format("  {} z[4] = {{zero, zero, zero, zero}}, F[4], J[4][4];", R));
  if (forward) {
    line("  // The paraxial guess: one full step from the axis ray solves the linear part.");
    line(fmt::format("  {}_sample_linear(lambda_nm, F, J);", p));
    line("  F[0] -= sensor[0]; F[1] -= sensor[1]; F[2] -= target[0]; F[3] -= target[1];");
  } else {
    line(fmt::format("  {}_sample_residual(z, sensor, target, in, F, J);", p));
    line("  // The paraxial guess: one full step from the sensor point's axial direction.");
  }
  line(fmt::format("  {{ {} step[4] = {{-F[0], -F[1], -F[2], -F[3]}};", R));
  line(fmt::format("    if ({}_sample_solve(J, step)) {{", p));
  line(fmt::format("      {} g[4];", R));
  line(fmt::format("      for (int k = 0; k < 4; ++k) g[k] = k < {} ? step[k] : zero;", n));
  line(
      fmt::format("      if (g[{0}] * g[{0}] + g[{1}] * g[{1}] < {2}) for "
                  "(int k = 0; k < 4; ++k) z[k] = g[k];",
                  forward ? 2 : 0, forward ? 3 : 1, L(1.0)));
  line("    }");
  line("  }");
  line(fmt::format("  {}_sample_residual(z, sensor, target, in, F, J);", p));
  line("  int converged = 0;");
  line("  for (int it = 0; it <= 30; ++it) {");
  line(fmt::format("    {} worst = zero;", R));
  line(fmt::format("    for (int k = 0; k < {}; ++k) worst = fmax(worst, fabs(F[k]));", n));
  line("    if (!(worst - worst == zero)) break;");
  line(
      fmt::format("    if (worst < {}_SAMPLE_TOLERANCE) {{ converged = 1; "
                  "*iterations = it; break; }}",
                  P));
  line("    if (it == 30) break;");
  line(fmt::format("    {} step[4] = {{-F[0], -F[1], -F[2], -F[3]}};", R));
  line(fmt::format("    if (!{}_sample_solve(J, step)) break;", p));
  line(fmt::format("    const {} merit = {}_sample_merit(F);", R, p));
  line(fmt::format("    {} alpha = {};", R, L(1.0)));
  line("    int accepted = 0;");
  line(fmt::format("    {} zt[4], Ft[4], Jt[4][4];", R));
  line(
      fmt::format("    for (int halving = 0; halving < 12 && !accepted; "
                  "++halving, alpha *= {}) {{",
                  L(0.5)));
  line(
      fmt::format("      for (int k = 0; k < 4; ++k) zt[k] = k < {} ? z[k] + "
                  "alpha * step[k] : zero;",
                  n));
  // A direction; in the fit's pupil and angle variables, an angle below 90 degrees.
  line(fmt::format("      if (!(zt[{0}] * zt[{0}] + zt[{1}] * zt[{1}] < {2})) continue;", forward ? 2 : 0,
                   forward ? 3 : 1, L(lens.input.pupil_angle ? M_PI * M_PI / 4 : 1.0)));
  line(fmt::format("      {}_sample_residual(zt, sensor, target, in, Ft, Jt);", p));
  line(fmt::format("      const {} mt = {}_sample_merit(Ft);", R, p));
  line(
      fmt::format("      if (mt - mt == zero && mt < ({} - {} * alpha) * "
                  "merit) accepted = 1;",
                  L(1.0), L(1e-4)));
  line("    }");
  line("    if (!accepted) break;");
  line(
      "    for (int k = 0; k < 4; ++k) { z[k] = zt[k]; F[k] = Ft[k]; for (int "
      "v = 0; v < 4; ++v) J[k][v] = Jt[k][v]; }");
  line("  }");
  line("  if (!converged) return 1;");
  line("  // F and J are those of z, the last point evaluated and accepted.");
  if (forward)
    line("  for (int k = 0; k < 4; ++k) in[k] = z[k];");
  else
    line("  in[2] = z[0]; in[3] = z[1];");
  line(
      "  // The rims and the transmittance, as the trace function sees the "
      "ray.");
  line(fmt::format("  {} traced[4], t;", R));
  line(fmt::format("  {} ray_in[5] = {{in[0], in[1], in[2], in[3], lambda_nm}};", R));
  if (lens.input.pupil_angle) {
    line("  {  // Newton ran in the fit's variables: back to the ray");
    line(fmt::format("    const {} theta = sqrt(in[2] * in[2] + in[3] * in[3]);", R));
    line(fmt::format("    const {} g = theta > {} ? sin(theta) / theta : {} - theta * theta * {};", R, L(1e-4), L(1.0),
                     L(1.0 / 6.0)));
    line(fmt::format("    const {} to_pupil = {} / cos(theta);", R, L(lens.input.pupil_mm)));
    line("    ray_in[2] = g * in[2];");
    line("    ray_in[3] = g * in[3];");
    pupil_to_ray(R, "    ");
    line("  }");
  }
  line(fmt::format("  if (!{}_trace(ray_in, traced, &t)) return 2;", p));
  if (lens.lambert)
    line(
        "  t /= sqrt(1 - traced[2] * traced[2] - traced[3] * traced[3]);  // "
        "the cosine is in the measure");
  if (forward) {
    line(
        "  // d(dx, dy at the sensor)/d(u, v) = K J^-1 [0 0; 0 0; r 0; 0 r], "
        "K the direction rows.");
    line(fmt::format("  {} cu[4] = {{zero, zero, radius, zero}}, cv[4] = {{zero, zero, zero, radius}};", R));
    line(fmt::format("  if (!{}_sample_solve2(J, cu, cv)) return 1;", p));
    line(fmt::format("  {} m[2][2], direction[2], K[2][4];", R));
    line(fmt::format("  {}_sample_direction(in, direction, K);", p));
    line("  for (int e = 0; e < 2; ++e) {");
    line("    m[e][0] = m[e][1] = zero;");
    line("    for (int v = 0; v < 4; ++v) { m[e][0] += K[e][v] * cu[v]; m[e][1] += K[e][v] * cv[v]; }");
    line("  }");
    line(fmt::format("  *weight = {} * t * fabs(m[0][0] * m[1][1] - m[0][1] * m[1][0]);", L(M_PI)));
  } else {
    line(
        fmt::format("  *weight = {} * t * radius * radius / fabs(J[0][0] * "
                    "J[1][1] - J[0][1] * J[1][0]);",
                    L(M_PI)));
  }
  line("  for (int k = 0; k < 4; ++k) ray[k] = ray_in[k];");
  line("  return 0;");
  line("}");
  line("");
  line(
      fmt::format("{}int {}_sample_aperture(const {} sensor[2], const {} "
                  "stop[2], {} lambda_nm, {} ray[4], {}* weight) {{",
                  entry, p, R, R, R, R, R));
  line("  int iterations;");
  line(
      fmt::format("  return {}_sample_aperture_status(sensor, stop, "
                  "lambda_nm, {}, ray, weight, &iterations) == 0;",
                  p, L(1.0)));
  line("}");
  line("");
  // The batch entry, spelled per target like PREFIX_trace_rays (emit/spelling.h).
  const bool loops = spelling.target == Target::c;
  const std::string in = loops ? "    " : "  ";
  const std::string space = spelling.buffer_space, restrict = restrict_of(spelling, P);
  line(
      fmt::format("// One {} per point: 5 reals in (sensor x, y, stop u, v, "
                  "lambda_nm), 7 out (x, y, dx, dy,",
                  spelling.target == Target::opencl ? "work item"
                  : loops                           ? "iteration"
                                                    : "thread"));
  line(
      "// weight, status, iterations). stop_scale = design f-number / wanted "
      "f-number, in (0, 1].");
  line(
      fmt::format("{} {}_sample_rays({}const {}* {}points, {}{}* {}out, int "
                  "n_rays, {} stop_scale) {{",
                  spelling.batch_head, p, space, R, restrict, space, R, restrict, R));
  line(spelling.batch_index);
  line(fmt::format("{}const {} sensor[2] = {{points[5 * i], points[5 * i + 1]}};", in, R));
  line(fmt::format("{}const {} stop[2] = {{points[5 * i + 2], points[5 * i + 3]}};", in, R));
  line(fmt::format("{}{} ray[4], weight;", in, R));
  line(in + "int iterations;");
  line(
      fmt::format("{}const int status = {}_sample_aperture_status(sensor, stop, points[5 * "
                  "i + 4], stop_scale, ray, &weight, &iterations);",
                  in, p));
  line(fmt::format("{}{}{}* o = out + 7 * i;", in, space, R));
  line(in + "for (int k = 0; k < 4; ++k) o[k] = ray[k];");
  line(in + "o[4] = weight;");
  line(fmt::format("{}o[5] = ({})status;", in, R));
  line(fmt::format("{}o[6] = ({})iterations;", in, R));
  if (*spelling.batch_close) line(spelling.batch_close);
  line("}");
  if (spelling.target == Target::opencl && forward) {
    // The lanes form (OpenCL): the same solver on P_LANES samples at once, as the trace's lanes
    // form is the trace on vectors. Each lane takes the scalar solver's steps: a lane that has
    // converged, failed or been rejected keeps its values (selects, not branches) while the others
    // go on, and the loops end when no lane is left.
    const std::string V = P + "_REALV";
    line("");
    line(fmt::format("// ---- Aperture sampling on {}_LANES samples at once (the lanes form) ----", P));
    line(fmt::format("#define {}_SAMPLE_LANES 1  // {}_sample_aperture_lanes is defined", P, p));
    if (symmetric) pair_function(V, "_lanes");
    system_function("sample_system", newton_sums, n_f, system_what, V, "_lanes");
    system_function("sample_direction", direction_sums, 2, direction_what, V, "_lanes");
    linear_function(V, "_lanes");
    // Gaussian elimination with partial pivoting on vectors: 1 in the lanes where a is regular.
    auto solve_lanes = [&](const std::string& name, const std::vector<std::string>& rhs) {
      std::string args;
      for (const std::string& r : rhs) args += fmt::format(", {} {}[4]", V, r);
      line(fmt::format("{} {} {}_{}_lanes({} a[4][4]{}) {{", helper, V, p, name, V, args));
      line(fmt::format("  const {0} zero = ({0})({1}), one = ({0})({2});", V, L(0.0), L(1.0)));
      line("  " + V + " regular = one;");
      for (int c = 0; c < 4; ++c) {
        for (int r = c + 1; r < 4; ++r) {
          line(fmt::format("  {{  // row {} up in the lanes where its pivot is larger", r));
          line(fmt::format("    const {} up = select(zero, one, fabs(a[{}][{}]) > fabs(a[{}][{}]));", V, r, c, c, c));
          auto exchange = [&](const std::string& lo, const std::string& hi) {
            line(fmt::format("    {{ const {} t = {}; {} = select(t, {}, up == one); {} = select({}, t, up == one); }}",
                             V, lo, lo, hi, hi, hi));
          };
          for (int k = c; k < 4; ++k) exchange(fmt::format("a[{}][{}]", c, k), fmt::format("a[{}][{}]", r, k));
          for (const std::string& v : rhs) exchange(fmt::format("{}[{}]", v, c), fmt::format("{}[{}]", v, r));
          line("  }");
        }
        line(fmt::format("  regular = select(zero, regular, fabs(a[{0}][{0}]) > zero);", c));
        line(fmt::format("  const {} inverse{} = one / a[{}][{}];", V, c, c, c));
        for (int r = c + 1; r < 4; ++r) {
          line(fmt::format("  {{ const {} m = a[{}][{}] * inverse{};", V, r, c, c));
          for (int k = c + 1; k < 4; ++k) line(fmt::format("    a[{0}][{1}] -= m * a[{2}][{1}];", r, k, c));
          for (const std::string& v : rhs) line(fmt::format("    {0}[{1}] -= m * {0}[{2}];", v, r, c));
          line("  }");
        }
      }
      for (int r = 3; r >= 0; --r)
        for (const std::string& v : rhs) {
          std::string e = fmt::format("  {}[{}] = ({}[{}]", v, r, v, r);
          for (int k = r + 1; k < 4; ++k) e += fmt::format(" - a[{}][{}] * {}[{}]", r, k, v, k);
          line(e + fmt::format(") * inverse{};", r));
        }
      line("  return regular;");
      line("}");
      line("");
    };
    solve_lanes("sample_solve", {"b"});
    solve_lanes("sample_solve2", {"b", "c"});
    line(fmt::format("{} {} {}_sample_merit_lanes(const {} F[4]) {{", helper, V, p, V));
    line("  return F[0] * F[0] + F[1] * F[1] + F[2] * F[2] + F[3] * F[3];");
    line("}");
    line("");
    line(fmt::format("{} void {}_sample_residual_lanes(const {} z[4], const {} sensor[2], const {} target[2], {} in[5],",
                     helper, p, V, V, V, V));
    line(fmt::format("                                      {} F[4], {} J[4][4]) {{", V, V));
    line(fmt::format("  {} f[4], df[4][4];", V));
    line("  for (int k = 0; k < 4; ++k) in[k] = z[k];");
    line(fmt::format("  {}_sample_system_lanes(in, f, df);", p));
    line("  F[0] = f[0] - sensor[0]; F[1] = f[1] - sensor[1]; F[2] = f[2] - target[0]; F[3] = f[3] - target[1];");
    line("  for (int k = 0; k < 4; ++k) for (int v = 0; v < 4; ++v) J[k][v] = df[k][v];");
    line("}");
    line("");
    line(fmt::format("// {}_sample_aperture_status on {}_LANES samples: returns the status per lane (0 converged,", p,
                     P));
    line("// 1 no convergence, 2 blocked, 3 bad input, as reals); ray, weight and iterations per lane as there.");
    line(fmt::format("static inline {0} {1}_sample_aperture_lanes(const {0} sensor[2], const {0} stop[2], {0} lambda_nm,",
                     V, p));
    line(fmt::format("                                          {} stop_scale, {} ray[4], {}* weight, {}* iterations) {{",
                     R, V, V, V));
    line(fmt::format("  const {0} zero = ({0})({1}), one = ({0})({2}), nan_value = ({0})(NAN);", V, L(0.0), L(1.0)));
    line("  for (int k = 0; k < 4; ++k) ray[k] = nan_value;");
    line("  *weight = zero;");
    line("  *iterations = zero;");
    line(fmt::format("  if (!(stop_scale > {} && stop_scale <= {})) return ({})({});", L(0.0), L(1.0), V, L(3.0)));
    line(fmt::format("  const {} input_ok = select(zero, one, sensor[0] - sensor[0] == zero && sensor[1] - sensor[1] == zero &&",
                     V));
    line("                                   lambda_nm > zero && stop[0] * stop[0] + stop[1] * stop[1] <= one);");
    line(fmt::format("  const {} radius = {} * stop_scale;", R, L(lens.apertures[stop].radius)));
    line(fmt::format("  const {} target[2] = {{stop[0] * radius, stop[1] * radius}};", V));
    line(fmt::format("  {} in[5] = {{zero, zero, zero, zero, lambda_nm}};", V));
    line(fmt::format("  {} z[4] = {{zero, zero, zero, zero}}, F[4], J[4][4];", V));
    line("  // The paraxial guess: one full step from the axis ray solves the linear part.");
    line(fmt::format("  {}_sample_linear_lanes(lambda_nm, F, J);", p));
    line("  F[0] -= sensor[0]; F[1] -= sensor[1]; F[2] -= target[0]; F[3] -= target[1];");
    line(fmt::format("  {{ {} step[4] = {{-F[0], -F[1], -F[2], -F[3]}};", V));
    line(fmt::format("    const {} regular = {}_sample_solve_lanes(J, step);", V, p));
    line("    for (int k = 0; k < 4; ++k)");
    line(fmt::format("      z[k] = select(z[k], step[k], regular == one && step[2] * step[2] + step[3] * step[3] < {});",
                     L(1.0)));
    line("  }");
    line(fmt::format("  {}_sample_residual_lanes(z, sensor, target, in, F, J);", p));
    line(fmt::format("  {} active = input_ok, converged = zero, steps = zero;", V));
    line("  for (int it = 0; it <= 30; ++it) {");
    line(fmt::format("    {} worst = zero;", V));
    line("    for (int k = 0; k < 4; ++k) worst = fmax(worst, fabs(F[k]));");
    line(fmt::format("    const {} finite = select(zero, one, worst - worst == zero);", V));
    line(fmt::format("    const {} done = select(zero, one, active == one && finite == one && worst < {}_SAMPLE_TOLERANCE);",
                     V, P));
    line("    converged = select(converged, one, done == one);");
    line(fmt::format("    steps = select(steps, ({})(({})it), done == one);", V, R));
    line("    active = select(zero, active, finite == one && done == zero);");
    line("    if (it == 30 || !any(active == one)) break;");
    line("    // Solved on a copy: the lanes that have converged keep their Jacobian for the weight.");
    line(fmt::format("    {} step[4] = {{-F[0], -F[1], -F[2], -F[3]}}, A[4][4];", V));
    line("    for (int k = 0; k < 4; ++k) for (int v = 0; v < 4; ++v) A[k][v] = J[k][v];");
    line(fmt::format("    active = select(zero, active, {}_sample_solve_lanes(A, step) == one);", p));
    line(fmt::format("    const {} merit = {}_sample_merit_lanes(F);", V, p));
    // A lane whose trial is accepted takes it at once: z, F and J change only where a trial is
    // taken, and a lane stops trying once it has taken one.
    line(fmt::format("    {} alpha = one, pending = active;", V));
    line("    for (int halving = 0; halving < 12 && any(pending == one); ++halving) {");
    line(fmt::format("      {} zc[4], Fc[4], Jc[4][4], inc[5] = {{zero, zero, zero, zero, lambda_nm}};", V));
    line("      for (int k = 0; k < 4; ++k) zc[k] = z[k] + alpha * step[k];");
    line(fmt::format("      {}_sample_residual_lanes(zc, sensor, target, inc, Fc, Jc);", p));
    line(fmt::format("      const {} mt = {}_sample_merit_lanes(Fc);", V, p));
    // A direction; in the fit's pupil and angle variables, an angle below 90 degrees.
    line(fmt::format("      const {} take = select(zero, one, pending == one && zc[2] * zc[2] + zc[3] * zc[3] < {} &&",
                     V, L(lens.input.pupil_angle ? M_PI * M_PI / 4 : 1.0)));
    line(fmt::format("                                        mt - mt == zero && mt < ({} - {} * alpha) * merit);",
                     L(1.0), L(1e-4)));
    line("      for (int k = 0; k < 4; ++k) {");
    line("        z[k] = select(z[k], zc[k], take == one);");
    line("        F[k] = select(F[k], Fc[k], take == one);");
    line("        for (int v = 0; v < 4; ++v) J[k][v] = select(J[k][v], Jc[k][v], take == one);");
    line("      }");
    line("      pending = select(pending, zero, take == one);");
    line(fmt::format("      alpha = select(alpha, alpha * {}, pending == one);", L(0.5)));
    line("    }");
    line("    active = select(zero, active, pending == zero);  // the lanes none of whose steps was accepted stop");
    line("  }");
    line("  *iterations = steps;");
    line(fmt::format("  {} status = select(({})({}), one, input_ok == one);", V, V, L(3.0)));
    line("  for (int k = 0; k < 4; ++k) in[k] = z[k];");
    line(fmt::format("  {} traced[4], t, ray_in[5] = {{in[0], in[1], in[2], in[3], lambda_nm}};", V));
    if (lens.input.pupil_angle) {
      line("  {  // Newton ran in the fit's variables: back to the ray");
      line(fmt::format("    const {} theta = sqrt(in[2] * in[2] + in[3] * in[3]);", V));
      line(fmt::format("    const {} g = select(one - theta * theta * {}, sin(theta) / theta, theta > {});", V,
                       L(1.0 / 6.0), L(1e-4)));
      line(fmt::format("    const {} to_pupil = {} / cos(theta);", V, L(lens.input.pupil_mm)));
      line("    ray_in[2] = g * in[2];");
      line("    ray_in[3] = g * in[3];");
      pupil_to_ray(V, "    ");
      line("  }");
    }
    line(fmt::format("  const {} pass = {}_trace_lanes(ray_in, traced, &t);", V, p));
    if (lens.lambert) line("  t /= sqrt(one - traced[2] * traced[2] - traced[3] * traced[3]);");
    line(fmt::format("  {} cu[4] = {{zero, zero, ({})(radius), zero}}, cv[4] = {{zero, zero, zero, ({})(radius)}};", V,
                     V, V));
    line(fmt::format("  const {} regular = {}_sample_solve2_lanes(J, cu, cv);", V, p));
    line(fmt::format("  {} m[2][2], direction[2], K[2][4];", V));
    line(fmt::format("  {}_sample_direction_lanes(in, direction, K);", p));
    line("  for (int e = 0; e < 2; ++e) {");
    line("    m[e][0] = m[e][1] = zero;");
    line("    for (int v = 0; v < 4; ++v) { m[e][0] += K[e][v] * cu[v]; m[e][1] += K[e][v] * cv[v]; }");
    line("  }");
    line(fmt::format("  status = select(status, ({})({}), converged == one && pass != one);", V, L(2.0)));
    line("  status = select(status, zero, converged == one && pass == one && regular == one);");
    line(fmt::format("  *weight = select(zero, {} * t * fabs(m[0][0] * m[1][1] - m[0][1] * m[1][0]), status == zero);",
                     L(M_PI)));
    line("  for (int k = 0; k < 4; ++k) ray[k] = select(nan_value, ray_in[k], status == zero);");
    line("  return status;");
    line("}");
  }
  return out;
}

SamplingOperations count_sampling_operations(const CompiledLens& lens, bool use_symmetry) {
  int stop = -1;
  for (std::size_t a = 0; a < lens.apertures.size(); ++a)
    if (lens.apertures[a].stop) stop = static_cast<int>(a);
  if (stop < 0) return {};
  const SamplerSystems systems = sampler_systems(lens, stop, use_symmetry);
  SamplingOperations ops;
  ops.newton = system_operations(systems.newton, systems.symmetric, lens.num_vars);
  if (!lens.reverse) ops.direction = system_operations(systems.direction, systems.symmetric, lens.num_vars);
  return ops;
}

}  // namespace polyopt
