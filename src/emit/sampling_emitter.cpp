#include "emit/sampling_emitter.h"

#include <fmt/format.h>

#include <cmath>
#include <vector>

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

/// p as a sum of coefficient * powers, pw[var][exponent] the powers of the
/// inputs.
std::string power_sum(const SparsePoly& p, const std::string& macro) {
  std::string s;
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    const double c = p.coefficients[t];
    if (c == 0) continue;
    s += fmt::format("\n      {} {}", c < 0 ? "-" : "+", literal(macro, std::fabs(c)));
    for (int v = 0; v < p.num_vars; ++v)
      if (p.term_exponents(t)[v] > 0) s += fmt::format(" * pw[{}][{}]", v, int(p.term_exponents(t)[v]));
  }
  return s.empty() ? literal(macro, 0.0) : s;
}

}  // namespace

std::string emit_sampling_opencl(const CompiledLens& lens, const std::string& p, const std::string& P) {
  return emit_sampling(lens, spelling_of(Target::opencl), p, P);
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
                          const std::string& P) {
  int stop = -1;
  for (std::size_t a = 0; a < lens.apertures.size(); ++a)
    if (lens.apertures[a].stop) stop = static_cast<int>(a);
  if (stop < 0) return "// No aperture stop among the compiled apertures: no " + p + "_sample_aperture.\n";

  const std::string R = P + "_REAL";
  auto L = [&](double v) { return literal(P, v); };
  const int nv = lens.num_vars;
  const bool forward = !lens.reverse;
  // The polynomials Newton needs: forward, the sensor position and direction
  // and the stop position (values and the four derivatives); reverse, the stop
  // position only.
  std::vector<const SparsePoly*> polys;
  if (forward)
    for (const SparsePoly& m : lens.main) polys.push_back(&m);
  polys.push_back(&lens.apertures[stop].x);
  polys.push_back(&lens.apertures[stop].y);
  int degree = 1;
  for (const SparsePoly* q : polys) degree = std::max(degree, q->max_degree());
  const int n_polys = static_cast<int>(polys.size());
  const int n = forward ? 4 : 2;      // unknowns
  const int first = forward ? 0 : 2;  // the first unknown input variable

  std::string out;
  auto line = [&out](const std::string& s) {
    out += s;
    out += '\n';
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

  // Values and derivatives of the polynomials at one input.
  line(
      fmt::format("// f[k] and df[k][v] = d f[k] / d input v (v = 0..3) for "
                  "the {} polynomials Newton uses.",
                  n_polys));
  line(
      fmt::format("{} void {}_sample_system(const {} in[5], {} "
                  "f[{}], {} df[{}][4]) {{",
                  spelling.helper, p, R, R, n_polys, R, n_polys));
  line(fmt::format("  {} pw[5][{}];", R, degree + 1));
  line(fmt::format("  for (int v = 0; v < 5; ++v) pw[v][0] = {};", L(1.0)));
  line("  for (int v = 0; v < 4; ++v) pw[v][1] = in[v];");
  line(fmt::format("  pw[4][1] = {};", nv == 5 ? fmt::format("in[4] - {}", L(lens.wavelength_nm)) : L(0.0)));
  line(
      fmt::format("  for (int v = 0; v < 5; ++v) for (int e = 2; e <= {}; "
                  "++e) pw[v][e] = pw[v][e - 1] * pw[v][1];",
                  degree));
  for (int k = 0; k < n_polys; ++k) {
    line(fmt::format("  f[{}] = {};", k, power_sum(*polys[k], P)));
    for (int v = 0; v < 4; ++v) line(fmt::format("  df[{}][{}] = {};", k, v, power_sum(derivative(*polys[k], v), P)));
  }
  line("}");
  line("");

  // Gaussian elimination with partial pivoting.
  line(
      "// Solves a x = b in place (n <= 4, b becomes x); 0 when a is "
      "singular. *det = det a.");
  line(
      fmt::format("{} int {}_sample_solve(int n, {} a[4][4], {} "
                  "b[4], {}* det) {{",
                  spelling.helper, p, R, R, R));
  line(fmt::format("  *det = {};", L(1.0)));
  line("  for (int c = 0; c < n; ++c) {");
  line("    int best = c;");
  line(
      "    for (int r = c + 1; r < n; ++r) if (fabs(a[r][c]) > "
      "fabs(a[best][c])) best = r;");
  line(fmt::format("    if (!(fabs(a[best][c]) > {})) return 0;", L(0.0)));
  line("    if (best != c) {");
  line(
      fmt::format("      for (int k = 0; k < n; ++k) {{ const {} t = a[c][k]; "
                  "a[c][k] = a[best][k]; a[best][k] = t; }}",
                  R));
  line(fmt::format("      {{ const {} t = b[c]; b[c] = b[best]; b[best] = t; }}", R));
  line("      *det = -*det;");
  line("    }");
  line("    *det *= a[c][c];");
  line("    for (int r = c + 1; r < n; ++r) {");
  line(fmt::format("      const {} m = a[r][c] / a[c][c];", R));
  line("      for (int k = c; k < n; ++k) a[r][k] -= m * a[c][k];");
  line("      b[r] -= m * b[c];");
  line("    }");
  line("  }");
  line("  for (int r = n - 1; r >= 0; --r) {");
  line("    for (int k = r + 1; k < n; ++k) b[r] -= a[r][k] * b[k];");
  line("    b[r] /= a[r][r];");
  line("  }");
  line("  return 1;");
  line("}");
  line("");

  // Residual and Jacobian at the unknowns z.
  const int sx = forward ? 4 : 0;  // index of the stop x polynomial
  line(
      "// The residual (sensor position - target, stop position - target) and "
      "its Jacobian at z.");
  line(
      fmt::format("{} void {}_sample_residual(const {} z[4], const "
                  "{} sensor[2], const {} target[2], {} in[5],",
                  spelling.helper, p, R, R, R, R));
  line(
      fmt::format("                                      {} F[4], {} J[4][4], "
                  "{} f[{}], {} df[{}][4]) {{",
                  R, R, R, n_polys, R, n_polys));
  line(
      fmt::format("  for (int k = 0; k < 4; ++k) {{ F[k] = {0}; for (int v = "
                  "0; v < 4; ++v) J[k][v] = {0}; }}",
                  L(0.0)));
  if (forward) {
    line("  for (int k = 0; k < 4; ++k) in[k] = z[k];");
  } else {
    line("  in[0] = sensor[0]; in[1] = sensor[1]; in[2] = z[0]; in[3] = z[1];");
  }
  line(fmt::format("  {}_sample_system(in, f, df);", p));
  int row = 0;
  if (forward) {
    line("  F[0] = f[0] - sensor[0]; F[1] = f[1] - sensor[1];");
    line(
        "  for (int v = 0; v < 4; ++v) { J[0][v] = df[0][v]; J[1][v] = "
        "df[1][v]; }");
    row = 2;
  }
  line(fmt::format("  F[{}] = f[{}] - target[0]; F[{}] = f[{}] - target[1];", row, sx, row + 1, sx + 1));
  line(
      fmt::format("  for (int v = 0; v < {}; ++v) {{ J[{}][v] = df[{}][v + "
                  "{}]; J[{}][v] = df[{}][v + {}]; }}",
                  n, row, sx, first, row + 1, sx + 1, first));
  line("}");
  line("");

  line(fmt::format("{} {} {}_sample_merit(const {} F[4]) {{", spelling.helper, R, p, R));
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
  line(
      fmt::format("  {} z[4] = {{zero, zero, zero, zero}}, F[4], J[4][4], "
                  "f[{}], df[{}][4], det;",
                  R, n_polys, n_polys));
  line(fmt::format("  {}_sample_residual(z, sensor, target, in, F, J, f, df);", p));
  line(
      "  // The paraxial guess: one full step from the axis ray solves the "
      "linear part.");
  line(fmt::format("  {{ {} step[4] = {{-F[0], -F[1], -F[2], -F[3]}};", R));
  line(fmt::format("    if ({}_sample_solve({}, J, step, &det)) {{", p, n));
  line(fmt::format("      {} g[4];", R));
  line(fmt::format("      for (int k = 0; k < 4; ++k) g[k] = k < {} ? step[k] : zero;", n));
  line(
      fmt::format("      if (g[{0}] * g[{0}] + g[{1}] * g[{1}] < {2}) for "
                  "(int k = 0; k < 4; ++k) z[k] = g[k];",
                  forward ? 2 : 0, forward ? 3 : 1, L(1.0)));
  line("    }");
  line("  }");
  line(fmt::format("  {}_sample_residual(z, sensor, target, in, F, J, f, df);", p));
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
  line(fmt::format("    if (!{}_sample_solve({}, J, step, &det)) break;", p, n));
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
  line(fmt::format("      {}_sample_residual(zt, sensor, target, in, Ft, Jt, f, df);", p));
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
  line(fmt::format("  {}_sample_residual(z, sensor, target, in, F, J, f, df);", p));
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
    line("    ray_in[0] = in[0] - to_pupil * ray_in[2];");
    line("    ray_in[1] = in[1] - to_pupil * ray_in[3];");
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
    line(
        fmt::format("  {} cu[4] = {{zero, zero, radius, zero}}, cv[4] = "
                    "{{zero, zero, zero, radius}}, Jc[4][4];",
                    R));
    line(
        "  for (int k = 0; k < 4; ++k) for (int v = 0; v < 4; ++v) Jc[k][v] = "
        "J[k][v];");
    line(fmt::format("  if (!{}_sample_solve(4, Jc, cu, &det)) return 1;", p));
    line(
        "  for (int k = 0; k < 4; ++k) for (int v = 0; v < 4; ++v) Jc[k][v] = "
        "J[k][v];");
    line(fmt::format("  if (!{}_sample_solve(4, Jc, cv, &det)) return 1;", p));
    line(fmt::format("  {} m[2][2];", R));
    line("  for (int e = 0; e < 2; ++e) {");
    line("    m[e][0] = m[e][1] = zero;");
    line(
        "    for (int v = 0; v < 4; ++v) { m[e][0] += df[2 + e][v] * cu[v]; "
        "m[e][1] += df[2 + e][v] * cv[v]; }");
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
  return out;
}

}  // namespace polyopt
