#include "emit/opencl_emitter.h"
#include "emit/sampling_emitter.h"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include "base/error.h"
#include "emit/blob.h"
#include "compile/symmetric_form.h"

namespace polyopt {
namespace {

using Exponents = std::array<std::uint8_t, 5>;

const char* const kVariableNames[5] = {"x", "y", "dx", "dy", "dl"};
/// The variables of the rotationally symmetric form (emit/symmetric_form.h).
const char* const kInvariantNames[5] = {"rho", "mu", "nu", "dl", ""};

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
using Plan = std::map<Exponents, Product, GradedOrder>;

Exponents term_exponents(const SparsePoly& p, std::size_t t) {
  Exponents e{};
  for (int v = 0; v < p.num_vars; ++v) e[v] = p.term_exponents(t)[v];
  return e;
}

void add_monomials(const SparsePoly& p, bool for_apertures, Plan& plan) {
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    if (p.coefficients[t] == 0) continue;
    const Exponents e = term_exponents(p, t);
    if (degree_of(e) < 2) continue;
    Product product;
    product.for_apertures = for_apertures;
    plan.emplace(e, product);  // keeps an existing entry
  }
}

/// Chooses a parent for every monomial that has none yet, from the highest down, adding the
/// parents that are missing. A parent already in the plan (or a variable) is preferred, so a
/// product tree shared by all polynomials needs as few extra products as possible.
void close_plan(Plan& plan, int num_vars) {
  for (auto it = plan.end(); it != plan.begin();) {
    --it;
    Product& product = it->second;
    if (product.var >= 0) continue;
    const Exponents& e = it->first;
    int chosen = -1;
    for (int v = num_vars - 1; v >= 0 && chosen < 0; --v) {
      if (e[v] == 0) continue;
      Exponents parent = e;
      --parent[v];
      if (degree_of(parent) < 2 || plan.count(parent)) chosen = v;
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
      plan.emplace(product.parent, missing);  // lower in the order: visited later in this loop
    }
  }
}

std::string monomial_name(const Exponents& e, int num_vars, const char* const* names = kVariableNames,
                          const char* prefix = "m") {
  if (degree_of(e) == 1)
    for (int v = 0; v < num_vars; ++v)
      if (e[v] == 1) return names[v];
  std::string name = prefix;
  for (int v = 0; v < num_vars; ++v) name += fmt::format("_{}", e[v]);
  return name;
}

/// A double as the shortest literal that reads back exactly, always with a '.' or an exponent
/// so that the float suffix can be pasted onto it.
std::string number(double v) {
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

class Source {
 public:
  explicit Source(std::string macro) : macro_(std::move(macro)) {}
  std::string real() const { return macro_ + "_REAL"; }
  std::string literal(double v) const { return fmt::format("{}_LITERAL({})", macro_, number(v)); }

  /// The polynomial as a sum of coefficient * monomial, one term a line; zero terms skipped.
  /// The polynomial as a sum of coefficient * monomial. Long sums are split into four partial
  /// sums (terms 0, 4, 8, ... in the first, 1, 5, 9, ... in the second, ...) added at the end:
  /// one chain of additions would make every term wait for the one before it, four chains
  /// keep the floating-point units busy.
  std::string sum(const SparsePoly& p, const std::string& indent, const char* const* names = kVariableNames,
                  const char* prefix = "m") const {
    std::vector<std::string> terms;
    for (std::size_t t = 0; t < p.num_terms(); ++t) {
      const double c = p.coefficients[t];
      if (c == 0) continue;
      const Exponents e = term_exponents(p, t);
      std::string term = literal(std::fabs(c));
      if (degree_of(e) > 0) term += " * " + monomial_name(e, p.num_vars, names, prefix);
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
    constexpr std::size_t kChains = 4, kSplitAbove = 8;
    if (terms.size() <= kSplitAbove) return chain(0, 1);
    std::string out;
    for (std::size_t k = 0; k < kChains; ++k) {
      if (k) out += fmt::format("\n{}+ ", indent);
      out += "(" + chain(k, kChains) + ")";
    }
    return out;
  }

 private:
  std::string macro_;
};

/// Text for inside a // comment: control characters escaped (a newline would end the comment).
std::string comment_text(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (c < 0x20 || c == 0x7f)
      out += fmt::format("\\x{:02x}", c);
    else
      out += static_cast<char>(c);
  }
  return out;
}

bool is_identifier(const std::string& s) {
  if (s.empty() || (s[0] >= '0' && s[0] <= '9')) return false;
  for (char c : s)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  return true;
}

std::string upper(std::string s) {
  for (char& c : s)
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  return s;
}

std::size_t nonzero_terms(const SparsePoly& p) {
  std::size_t n = 0;
  for (double c : p.coefficients) n += c != 0;
  return n;
}


/// The end of the device function: a blocked or non-finite ray is NaN, else the outputs.
template <class Line>
void emit_result(const Source& src, const std::string& p, Line&& line) {
  const std::string zero = src.literal(0.0);
  auto is_finite = [&](const char* v) { return fmt::format("{0} - {0} == {1}", v, zero); };
  line(fmt::format("  if (!pass || !({} && {} && {} && {} && {}) ||", is_finite("out_x"), is_finite("out_y"),
                   is_finite("out_dx"), is_finite("out_dy"), is_finite("out_t")));
  line(fmt::format("      out_dx * out_dx + out_dy * out_dy >= {})", src.literal(1.0)));
  line(fmt::format("    return {}_blocked(out, transmittance);", p));
  line("  out[0] = out_x;");
  line("  out[1] = out_y;");
  line("  out[2] = out_dx;");
  line("  out[3] = out_dy;");
  line("  *transmittance = out_t;");
  line("  return 1;");
}

/// The __kernel wrapper over buffers of rays, after the device function.
template <class Line>
std::string finish_kernel(std::string& out, const Source& src, const std::string& p, const std::string& R, Line&& line) {
  line("// One work item per ray: 5 reals in (x, y, dx, dy, lambda_nm), 6 out (x, y, dx, dy, transmittance, valid).");
  line(fmt::format("__kernel void {}_trace_rays(__global const {}* rays_in, __global {}* rays_out, int n_rays) {{",
                   p, R, R));
  line("  const size_t i = get_global_id(0);");
  line("  if (n_rays <= 0 || i >= (size_t)n_rays) return;");
  line(fmt::format("  {} in[5], out[4], transmittance;", R));
  line("  for (int k = 0; k < 5; ++k) in[k] = rays_in[5 * i + k];");
  line(fmt::format("  const int valid = {}_trace(in, out, &transmittance);", p));
  line(fmt::format("  __global {}* o = rays_out + 6 * i;", R));
  line("  for (int k = 0; k < 4; ++k) o[k] = out[k];");
  line("  o[4] = transmittance;");
  line(fmt::format("  o[5] = valid ? {} : {};", src.literal(1.0), src.literal(0.0)));
  line("}");
  return out;
}

/// The device function's body for a rotationally symmetric lens: the invariants, their
/// monomials, and each output vector as A (x, y) + B (dx, dy).
template <class Line>
void emit_symmetric_body(const SymmetricForm& form, const CompiledLens& lens, const Source& src, const std::string& p,
                         Line&& line) {
  const std::string R = src.real();
  const int ni = form.num_invariants;
  Plan plan;
  auto add = [&](const SparsePoly& poly) { add_monomials(poly, false, plan); };
  for (const RadialPair& a : form.apertures) {
    add(a.a);
    add(a.b);
  }
  add(form.position.a);
  add(form.position.b);
  add(form.direction.a);
  add(form.direction.b);
  add(form.transmittance);
  close_plan(plan, ni);
  line("");
  line("  // The lens is rotationally symmetric: every output depends on the invariants of the ray.");
  line(fmt::format("  const {} rho = x * x + y * y;", R));
  line(fmt::format("  const {} mu = dx * dx + dy * dy;", R));
  line(fmt::format("  const {} nu = x * dx + y * dy;", R));
  if (!plan.empty()) {
    line("  // Their monomials, each a lower one times one invariant.");
    for (const auto& [e, product] : plan)
      line(fmt::format("  const {} {} = {} * {};", R, monomial_name(e, ni, kInvariantNames, "s"),
                       monomial_name(product.parent, ni, kInvariantNames, "s"), kInvariantNames[product.var]));
  }
  auto sum = [&](const SparsePoly& poly) { return src.sum(poly, "        ", kInvariantNames, "s"); };
  if (!form.apertures.empty()) {
    line("");
    line("  // The aperture tests: the position on each surface, A (x, y) + B (dx, dy), within its radius:");
    line("  // |A (x, y) + B (dx, dy)|^2 = A^2 rho + 2 A B nu + B^2 mu (NaN fails).");
  }
  for (std::size_t i = 0; i < form.apertures.size(); ++i) {
    const Aperture& ap = lens.apertures[i];
    line(fmt::format("  {{  // aperture {}: surface {} ({}), radius {} mm", i, ap.surface, ap.stop ? "stop" : "rim",
                     number(ap.radius)));
    line(fmt::format("    const {} a = {};", R, sum(form.apertures[i].a)));
    line(fmt::format("    const {} b = {};", R, sum(form.apertures[i].b)));
    line(fmt::format("    pass &= a * a * rho + {} * a * b * nu + b * b * mu <= {};", src.literal(2.0),
                     src.literal(ap.radius * ap.radius)));
    line("  }");
  }
  line("");
  line("  // The outputs: position and direction on the output plane, and the transmittance.");
  line(fmt::format("  const {} pa = {};", R, sum(form.position.a)));
  line(fmt::format("  const {} pb = {};", R, sum(form.position.b)));
  line(fmt::format("  const {} da = {};", R, sum(form.direction.a)));
  line(fmt::format("  const {} db = {};", R, sum(form.direction.b)));
  line(fmt::format("  const {} out_x = pa * x + pb * dx;", R));
  line(fmt::format("  const {} out_y = pa * y + pb * dy;", R));
  line(fmt::format("  const {} out_dx = da * x + db * dx;", R));
  line(fmt::format("  const {} out_dy = da * y + db * dy;", R));
  line(fmt::format("  const {} out_t = {};", R, sum(form.transmittance)));
  emit_result(src, p, line);
}
}  // namespace

std::string sanitize_identifier(const std::string& name) {
  std::string out;
  bool separator = false;
  for (char raw : name) {
    char c = raw;
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    if ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9')) {
      if (separator && !out.empty()) out += '_';
      separator = false;
      out += c;
    } else {
      separator = true;
    }
  }
  if (out.empty()) return "lens";
  if (out[0] >= '0' && out[0] <= '9') return "lens_" + out;
  return out;
}

std::string emit_opencl(const CompiledLens& lens, const EmitOptions& options) {
  check_storable(lens, lens.name.empty() ? std::string("emit_opencl") : "emit_opencl of " + lens.name);
  if (!options.prefix.empty() && !is_identifier(options.prefix))
    throw Error("prefix", fmt::format("'{}' is not an identifier: use a-z, 0-9 and _, not starting with a digit",
                                      options.prefix));
  const std::string p = options.prefix.empty() ? sanitize_identifier(lens.name) : options.prefix;
  const std::string P = upper(p);
  const Source src(P);
  const std::string R = src.real();
  const int nv = lens.num_vars;

  // Plan the shared products: first those the aperture tests need, then the rest.
  Plan plan;
  for (const Aperture& ap : lens.apertures) {
    add_monomials(ap.x, true, plan);
    add_monomials(ap.y, true, plan);
  }
  close_plan(plan, nv);
  for (const SparsePoly& poly : lens.main) add_monomials(poly, false, plan);
  add_monomials(lens.modulation, false, plan);
  close_plan(plan, nv);
  std::size_t aperture_products = 0;
  for (const auto& entry : plan) aperture_products += entry.second.for_apertures;

  std::string out;
  auto line = [&out](const std::string& s) {
    out += s;
    out += '\n';
  };

  // Header comment.
  static const char* const kVariableDescriptions[2] = {"(x, y, dx, dy)", "(x, y, dx, dy, lambda - lambda0)"};
  line(fmt::format("// Generated by polyopt from the lens \"{}\". Do not edit: compile the lens again.", comment_text(lens.name)));
  line("//");
  line(fmt::format("// Polynomial optics of degree {} in {} variables {}, lambda0 = {} nm; positions in mm,",
                   lens.degree, nv, kVariableDescriptions[nv - 4], number(lens.wavelength_nm)));
  line("// directions as direction cosines (docs/conventions.md).");
  line(fmt::format("// Traced {}; image plane {} mm after the last vertex; output dz sign {}{}.",
                   lens.reverse ? "from the image to the object side (reverse)" : "from the object to the image side",
                   number(lens.image_distance_mm), lens.output_dir > 0 ? "+1" : "-1",
                   lens.lambert ? "; the transmittance includes the Lambertian cosine" : ""));
  if (lens.domain.fitted) {
    // A fit holds where it was trained: say where, so a renderer can keep its rays inside.
    line("// Fitted by least squares to exactly traced rays (polyopt compile --fit), valid over the inputs");
    line(fmt::format("// {}.", lens.domain.describe(nv)));
  } else {
    line("// Taylor expansion about the axis ray.");
  }
  line(fmt::format("// Terms: main x {}, y {}, dx {}, dy {}; modulation {}; {} aperture test{}.",
                   nonzero_terms(lens.main[0]), nonzero_terms(lens.main[1]), nonzero_terms(lens.main[2]),
                   nonzero_terms(lens.main[3]), nonzero_terms(lens.modulation), lens.apertures.size(),
                   lens.apertures.size() == 1 ? "" : "s"));
  for (std::size_t a = 0; a < lens.apertures.size(); ++a) {
    const Aperture& ap = lens.apertures[a];
    line(fmt::format("//   aperture {}: surface {} ({}), radius {} mm, x {} and y {} terms", a, ap.surface,
                     ap.stop ? "stop" : "rim", number(ap.radius), nonzero_terms(ap.x), nonzero_terms(ap.y)));
  }
  line(fmt::format("// Monomials: {} products, each computed once ({} of them before the aperture tests).",
                   plan.size(), aperture_products));
  line("//");
  line("// Entry points:");
  line(fmt::format("//   int {}_trace(const {} in[5], {} out[4], {}* transmittance);", p, R, R, R));
  line(fmt::format("//     in = (x, y, dx, dy, lambda_nm){}; returns 1 when the ray passes", nv == 4 ? ", lambda ignored" : ""));
  line("//     (out = x, y, dx, dy on the output plane), 0 when it is blocked (dx^2 + dy^2 >= 1, a");
  line("//     non-finite input, an aperture test, a non-finite result, an output direction with");
  line("//     dx^2 + dy^2 >= 1); then out and *transmittance are NaN.");
  line(fmt::format("//   __kernel void {}_trace_rays(__global const {}* rays_in, __global {}* rays_out, int n_rays);", p, R, R));
  line("//     one work item per ray; rays_in: 5 reals per ray, rays_out: 6 (x, y, dx, dy, transmittance,");
  line("//     valid = 1 or 0).");
  line(fmt::format("// {} is {} unless defined before this source (with {}_LITERAL(v), which makes a literal",
                   R, options.double_precision ? "double" : "float", P));
  line("// of that type). Do not build with -cl-finite-math-only or -cl-fast-relaxed-math: blocked rays are NaN.");
  line("");

  // The real type.
  if (options.double_precision) line("#pragma OPENCL EXTENSION cl_khr_fp64 : enable");
  line(fmt::format("#ifndef {}", R));
  line(fmt::format("#define {} {}", R, options.double_precision ? "double" : "float"));
  line("#endif");
  line(fmt::format("#ifndef {}_LITERAL", P));
  line(fmt::format("#define {}_LITERAL(v) {}", P, options.double_precision ? "v" : "v##f"));
  line("#endif");
  line("");

  line("// Marks a ray as blocked.");
  // static inline: the functions are inlined into the caller's kernel, which lets the OpenCL
  // compiler vectorise the work-item loop across rays (PoCL does not vectorise across a call).
  line(fmt::format("static inline int {}_blocked({} out[4], {}* transmittance) {{", p, R, R));
  line(fmt::format("  out[0] = out[1] = out[2] = out[3] = ({})NAN;", R));
  line(fmt::format("  *transmittance = ({})NAN;", R));
  line("  return 0;");
  line("}");
  line("");

  line(fmt::format("static inline int {}_trace(const {} in[5], {} out[4], {}* transmittance) {{", p, R, R, R));
  for (int v = 0; v < 4; ++v) line(fmt::format("  const {} {} = in[{}];", R, kVariableNames[v], v));
  if (nv == 5) line(fmt::format("  const {} dl = in[4] - {};", R, src.literal(lens.wavelength_nm)));
  line("");
  line("  // The input must be a ray.");
  // v - v == 0 exactly when v is finite (NaN and infinities give NaN): plain arithmetic, which
  // vectorises where a call to isfinite() may not.
  const std::string zero = src.literal(0.0);
  auto is_finite = [&](const char* v) { return fmt::format("{0} - {0} == {1}", v, zero); };
  std::string finite = is_finite("x") + " && " + is_finite("y") + " && " + is_finite("dx") + " && " + is_finite("dy");
  if (nv == 5) finite += " && " + is_finite("dl");
  // Without early returns: every work item runs the same instructions, so an implementation
  // can vectorise across rays (PoCL on the CPU does); a blocked ray only clears `pass`.
  line(fmt::format("  int pass = ({}) && dx * dx + dy * dy < {};", finite, src.literal(1.0)));

  const std::optional<SymmetricForm> form = options.use_symmetry ? find_symmetric_form(lens) : std::nullopt;
  if (form) {
    emit_symmetric_body(*form, lens, src, p, line);
    line("}");
    line("");
    return finish_kernel(out, src, p, R, line) + emit_sampling_opencl(lens, p, P);
  }

  auto emit_products = [&](bool for_apertures) {
    for (const auto& [e, product] : plan)
      if (product.for_apertures == for_apertures)
        line(fmt::format("  const {} {} = {} * {};", R, monomial_name(e, nv), monomial_name(product.parent, nv),
                         kVariableNames[product.var]));
  };
  if (!lens.apertures.empty()) {
    line("");
    if (aperture_products > 0) {
      line("  // The monomials of the aperture tests, each a lower one times one variable.");
      emit_products(true);
      line("");
    }
    line("  // The aperture tests: the ray's position on each surface within its radius (NaN fails).");
    for (std::size_t a = 0; a < lens.apertures.size(); ++a) {
      const Aperture& ap = lens.apertures[a];
      line(fmt::format("  {{  // aperture {}: surface {} ({}), radius {} mm", a, ap.surface, ap.stop ? "stop" : "rim",
                       number(ap.radius)));
      line(fmt::format("    const {} ax = {};", R, src.sum(ap.x, "        ")));
      line(fmt::format("    const {} ay = {};", R, src.sum(ap.y, "        ")));
      line(fmt::format("    pass &= ax * ax + ay * ay <= {};", src.literal(ap.radius * ap.radius)));
      line("  }");
    }
  }
  if (plan.size() > aperture_products) {
    line("");
    line(fmt::format("  // The {}monomials of the outputs, each a lower one times one variable.",
                     aperture_products > 0 ? "other " : ""));
    emit_products(false);
  }

  line("");
  line("  // The outputs: position and direction on the output plane, and the transmittance.");
  static const char* const kOutputs[4] = {"out_x", "out_y", "out_dx", "out_dy"};
  for (int i = 0; i < 4; ++i) line(fmt::format("  const {} {} = {};", R, kOutputs[i], src.sum(lens.main[i], "      ")));
  line(fmt::format("  const {} out_t = {};", R, src.sum(lens.modulation, "      ")));
  emit_result(src, p, line);
  line("}");
  line("");

  return finish_kernel(out, src, p, R, line) + emit_sampling_opencl(lens, p, P);
}

}  // namespace polyopt
