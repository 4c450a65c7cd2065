#include "emit/emitter.h"
#include "emit/sampling_emitter.h"

#include <fmt/format.h>

#include <cstdint>
#include <map>

#include "base/error.h"
#include "compile/eval_plan.h"
#include "emit/blob.h"

namespace polyopt {
namespace {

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

/// A vector of 16 lanes being assembled: the expression, and for each lane it has so far the
/// element of the expression that holds it.
struct LaneParts {
  std::string expr;
  std::map<int, int> element;  // lane -> element
};

/// Lines declaring `temp`N temporaries (of type `vector`) that assemble a 16-lane vector from
/// `parts` (whose lanes are disjoint) by a tree of shuffles of two vectors each (clang's
/// __builtin_shufflevector: constant indices, whatever the real type); returns the expression of
/// the result, lane t in element t.
std::string shuffle_tree(std::vector<LaneParts> parts, const std::string& vector, const std::string& temp,
                         std::vector<std::string>& lines) {
  constexpr int kLanes = 16;
  auto shuffle = [&](const LaneParts& a, const LaneParts* b) {
    std::string indices;
    LaneParts merged;
    for (int t = 0; t < kLanes; ++t) {
      int index = 0;  // a lane neither part has: any element
      if (a.element.count(t)) {
        index = a.element.at(t);
      } else if (b && b->element.count(t)) {
        index = kLanes + b->element.at(t);
      }
      if (a.element.count(t) || (b && b->element.count(t))) merged.element[t] = t;
      indices += fmt::format("{}{}", t ? ", " : "", index);
    }
    merged.expr = fmt::format("{}{}", temp, lines.size());
    lines.push_back(fmt::format("    const {} {} = __builtin_shufflevector({}, {}, {});", vector, merged.expr, a.expr,
                                b ? b->expr : a.expr, indices));
    return merged;
  };
  while (parts.size() > 1) {
    std::vector<LaneParts> next;
    for (std::size_t i = 0; i < parts.size(); i += 2)
      next.push_back(i + 1 < parts.size() ? shuffle(parts[i], &parts[i + 1]) : parts[i]);
    parts = next;
  }
  for (int t = 0; t < kLanes; ++t)
    if (!parts[0].element.count(t) || parts[0].element.at(t) != t) return shuffle(parts[0], nullptr).expr;
  return parts[0].expr;
}

/// The transposition between interleaved rays (`reals` per ray, 16 rays in `reals` vectors of
/// 16, as loaded) and one vector per real (lane j = ray j), by shuffles: to_lanes from the
/// interleaved source[v] into target[k], else from the lanes source[k] into interleaved target[v].
std::vector<std::string> transpose16(int reals, bool to_lanes, const std::string& vector,
                                     const std::string& source_name, const std::string& target_name) {
  constexpr int kLanes = 16;
  std::vector<std::string> lines;
  for (int target = 0; target < reals; ++target) {
    // The parts of the target vector, one per source vector that holds some of its lanes.
    std::vector<LaneParts> parts(static_cast<std::size_t>(reals));
    for (int t = 0; t < kLanes; ++t) {
      // Element e of the interleaved reals is real e % reals of ray e / reals.
      const int e = to_lanes ? reals * t + target : kLanes * target + t;
      const int source = to_lanes ? e / kLanes : e % reals, element = to_lanes ? e % kLanes : e / reals;
      parts[static_cast<std::size_t>(source)].element[t] = element;
    }
    std::vector<LaneParts> used;
    for (int v = 0; v < reals; ++v)
      if (!parts[static_cast<std::size_t>(v)].element.empty()) {
        parts[static_cast<std::size_t>(v)].expr = fmt::format("{}[{}]", source_name, v);
        used.push_back(parts[static_cast<std::size_t>(v)]);
      }
    const std::string result = shuffle_tree(used, vector, fmt::format("{}{}_", to_lanes ? "in" : "out", target), lines);
    lines.push_back(fmt::format("    {}[{}] = {};", target_name, target, result));
  }
  return lines;
}

/// Everything one file of generated code needs to know, and its text.
struct Generator {
  const CompiledLens& lens;
  const EvalPlan& plan;
  const Spelling& spelling;
  const EmitOptions& options;
  std::string p, P, R;
  Source src;
  std::string out;
  /// Of the trace function: the target's entry qualifiers for PREFIX_trace, its helpers' for a
  /// ghost's (which only PREFIX_ghost_trace calls).
  const char* qualifiers;

  Generator(const CompiledLens& l, const EvalPlan& pl, const Spelling& s, const EmitOptions& o,
            const std::string& prefix)
      : lens(l),
        plan(pl),
        spelling(s),
        options(o),
        p(prefix),
        P(upper(prefix)),
        R(P + "_REAL"),
        src(P, pl),
        qualifiers(s.entry) {}

  void line(const std::string& s) {
    out += s;
    out += '\n';
  }
  std::string restrict_pointer() const { return restrict_of(spelling, P); }
  std::string trace_signature() const {
    return fmt::format("int {}_trace(const {} in[5], {} out[4], {}* transmittance)", p, R, R, R);
  }
  std::string lanes_signature() const {
    return fmt::format("{0}_REALV {1}_trace_lanes(const {0}_REALV in[5], {0}_REALV out[4], {0}_REALV* transmittance)",
                       P, p);
  }
  std::string lanes_kernel_signature(const char* name) const {
    return fmt::format("__kernel void {}_{}(__global const {}* rays_in, __global {}* rays_out, int n_rays)", p, name, R,
                       R);
  }
  /// PREFIX_trace_rays, or with `ghost` PREFIX_ghost_trace_rays(int ghost, ...).
  std::string batch_signature(bool ghost = false) const {
    const std::string space = spelling.buffer_space, restrict = restrict_pointer();
    return fmt::format("{} {}_{}trace_rays({}{}const {}* {}rays_in, {}{}* {}rays_out, int n_rays)", spelling.batch_head,
                       p, ghost ? "ghost_" : "", ghost ? "int ghost, " : "", space, R, restrict, space, R, restrict);
  }
  std::string ghost_trace_signature() const {
    return fmt::format("int {}_ghost_trace(int ghost, const {} in[5], {} out[4], {}* transmittance)", p, R, R, R);
  }
  std::string ghost_path_signature() const {
    return fmt::format("int {}_ghost_path(int ghost, int surfaces[2], {}* intensity)", p, R);
  }
  std::string is_finite(const std::string& v) const { return fmt::format("{0} - {0} == {1}", v, src.literal(0.0)); }

  void header_comment();
  void real_type();
  void lane_types();
  void trace_function(bool lanes = false);
  void batch_function(bool ghost = false);
  void ghost_functions();
  void lane_kernels();
};

void Generator::header_comment() {
  const int nv = lens.num_vars;
  static const char* const kVariableDescriptions[2] = {"(x, y, dx, dy)", "(x, y, dx, dy, lambda - lambda0)"};
  line(fmt::format("// Generated by polyopt from the lens \"{}\" ({}). Do not edit: compile the lens again.",
                   comment_text(lens.name), spelling.language));
  line("//");
  line(fmt::format("// Polynomial optics of degree {} in {} variables {}, lambda0 = {} nm; positions in mm,",
                   lens.degree, nv, kVariableDescriptions[nv - 4], number_literal(lens.wavelength_nm)));
  line("// directions as direction cosines (docs/conventions.md).");
  line(fmt::format("// Traced {}; image plane {} mm after the last vertex; output dz sign {}{}.",
                   lens.reverse ? "from the image to the object side (reverse)" : "from the object to the image side",
                   number_literal(lens.image_distance_mm), lens.output_dir > 0 ? "+1" : "-1",
                   lens.lambert ? "; the transmittance includes the Lambertian cosine" : ""));
  if (lens.domain.fitted) {
    // A fit holds where it was trained: say where, so a renderer can keep its rays inside.
    line("// Fitted by least squares to exactly traced rays (polyopt compile --fit), valid over the inputs");
    line(fmt::format("// {}{}.", lens.domain.describe(nv),
                     lens.input.pupil_angle ? " of the fit's variables (see <prefix>_trace)" : ""));
  } else {
    line("// Taylor expansion about the axis ray.");
  }
  line(fmt::format("// Terms: main x {}, y {}, dx {}, dy {}; modulation {}; {} aperture test{}.",
                   nonzero_terms(lens.main[0]), nonzero_terms(lens.main[1]), nonzero_terms(lens.main[2]),
                   nonzero_terms(lens.main[3]), nonzero_terms(lens.modulation), lens.apertures.size(),
                   lens.apertures.size() == 1 ? "" : "s"));
  for (std::size_t a = 0; a < lens.apertures.size(); ++a) {
    const Aperture& ap = lens.apertures[a];
    line(fmt::format("//   aperture {}: surface {} ({}), radius {} mm{}, x {} and y {} terms", a, ap.surface,
                     ap.stop ? "stop" : "rim", number_literal(ap.radius),
                     ap.obscuration > 0 ? ", central obscuration " + number_literal(ap.obscuration) + " mm" : "",
                     nonzero_terms(ap.x), nonzero_terms(ap.y)));
  }
  line(fmt::format("// Monomials{}: {} products, each computed once ({} of them before the aperture tests).",
                   plan.symmetric ? " of the invariants rho, mu, nu (rotationally symmetric form)" : "",
                   plan.num_products(), plan.aperture_products));
  line("//");
  line("// Entry points:");
  line(fmt::format("//   {};", trace_signature()));
  line(fmt::format("//     in = (x, y, dx, dy, lambda_nm){}; returns 1 when the ray passes",
                   nv == 4 ? ", lambda ignored" : ""));
  line("//     (out = x, y, dx, dy on the output plane), 0 when it is blocked (dx^2 + dy^2 >= 1, a");
  line("//     non-finite input, an aperture test, a non-finite result, an output direction with");
  line("//     dx^2 + dy^2 >= 1); then out and *transmittance are NaN.");
  line(fmt::format("//   {};", batch_signature()));
  switch (spelling.target) {
    case Target::opencl:
      line("//     one work item per ray; rays_in: 5 reals per ray, rays_out: 6 (x, y, dx, dy, transmittance,");
      line("//     valid = 1 or 0).");
      line(fmt::format("//   {};", lanes_kernel_signature("trace_soa")));
      line("//     structure of arrays: rays_in is 5 planes of n_rays reals (x..., y..., dx..., dy..., lambda_nm...),");
      line("//     rays_out 6 (x, y, dx, dy, transmittance, valid).");
      line(fmt::format("//   {};", lanes_kernel_signature("trace_rays_lanes")));
      line("//     the layout of trace_rays.");
      line(fmt::format(
          "//     Both trace {0}_LANES rays per work item (launch at least (n_rays + {0}_LANES - 1) / {0}_LANES;", P));
      line("//     more are harmless) on OpenCL vector types, the same arithmetic as trace_rays: the form for");
      line("//     CPU devices, whose compilers vectorise it whatever the lens; trace_rays suits GPUs.");
      line(fmt::format("//   {};", lanes_signature()));
      line(
          fmt::format("//     {}_trace on {}_LANES rays, for kernels of your own; it returns 1 in the lanes that pass, "
                      "0 elsewhere.",
                      p, P));
      break;
    case Target::cuda:
      line("//     one thread per ray (any 1-D grid of at least n_rays threads, e.g. blocks of 256);");
      line("//     rays_in: 5 reals per ray, rays_out: 6 (x, y, dx, dy, transmittance, valid = 1 or 0).");
      line(fmt::format("//   {}_trace is __host__ __device__: call it from your own kernels or on the host.", p));
      line("//   Include this header in one translation unit per kernel module; the kernel is static.");
      break;
    case Target::c:
      line("//     loops over the rays; rays_in: 5 reals per ray, rays_out: 6 (x, y, dx, dy, transmittance,");
      line("//     valid = 1 or 0); the buffers must not overlap. Usable from C++ (extern \"C\").");
      line(fmt::format("//   Compile the .c with the same {} as the code that includes the .h.", R));
      break;
  }
  if (!lens.ghosts.empty()) {
    line(fmt::format("// Ghosts (lens flare): {} two-reflection paths, each its own system of the same input ray;",
                     lens.ghosts.size()));
    line(fmt::format("// {}_GHOST_COUNT of them, numbered from 0:", P));
    line(fmt::format("//   {};", ghost_trace_signature()));
    line(fmt::format("//     as {}_trace, for the light reflected at surface j, then at i < j (its transmittance", p));
    line("//     carries both reflectances); an unknown ghost is blocked.");
    line(fmt::format("//   {};", ghost_path_signature()));
    line("//     the table below: surfaces = (j, i) and the intensity on the axis ray, against the direct");
    line("//     image's ~1, so that a renderer can skip the faint ghosts; returns 0 for an unknown ghost.");
    line(fmt::format("//   {};", batch_signature(true)));
    line(fmt::format("//     as {}_trace_rays, for one ghost.", p));
    line("//   ghost  surfaces (j, i)  intensity  terms");
    for (std::size_t g = 0; g < lens.ghosts.size(); ++g) {
      const CompiledGhost& ghost = lens.ghosts[g];
      line(fmt::format("//   {:5}  {:>15}  {:9.3g}  {}", g, fmt::format("{}, {}", ghost.path.first, ghost.path.second),
                       ghost.intensity, total_terms(ghost.system)));
    }
  }
  line(fmt::format("// {} is {} unless defined before this {} (with {}_LITERAL(v), which makes a literal", R,
                   options.double_precision ? "double" : "float", spelling.target == Target::opencl ? "source" : "file",
                   P));
  if (spelling.target == Target::opencl)
    line("// of that type). Do not build with -cl-finite-math-only or -cl-fast-relaxed-math: blocked rays are NaN.");
  else
    line("// of that type). Do not build with -ffast-math or --use_fast_math: blocked rays are NaN.");
  line("");
}

void Generator::real_type() {
  if (options.double_precision && spelling.target == Target::opencl)
    line("#pragma OPENCL EXTENSION cl_khr_fp64 : enable");
  line(fmt::format("#ifndef {}", R));
  line(fmt::format("#define {} {}", R, options.double_precision ? "double" : "float"));
  line("#endif");
  line(fmt::format("#ifndef {}_LITERAL", P));
  line(fmt::format("#define {}_LITERAL(v) {}", P, options.double_precision ? "v" : "v##f"));
  line("#endif");
}

void Generator::trace_function(bool lanes) {
  const int nv = lens.num_vars;
  static const char* const kVariableNames[4] = {"x", "y", "dx", "dy"};
  // The lanes form is the same text on vectors of P_LANES rays (OpenCL C's vector types): the
  // declarations change type, and the blocked rays are selected instead of returned early.
  const std::string real = lanes ? P + "_REALV" : R;
  if (lanes) {
    line(fmt::format(
        "// {}_trace on {}_LANES rays at once, as vectors: 1 in the lanes that pass, 0 (and NaN) in the others.", p,
        P));
    // An OpenCL compiler for a CPU may pack the one-ray function's independent sums into short
    // vectors (PoCL 3 does, before it vectorises across work items), after which the work-item
    // loop is not vectorised at all; written on vectors, every lane is a ray whatever it does.
  } else {
    line("// Marks a ray as blocked.");
    // Inlined into the caller: the OpenCL compiler vectorises the work-item loop across rays only
    // without a call (PoCL does not vectorise across one), and so does a C compiler's loop.
    line(fmt::format("{} int {}_blocked({} out[4], {}* transmittance) {{", spelling.helper, p, real, real));
    line(fmt::format("  out[0] = out[1] = out[2] = out[3] = ({})NAN;", real));
    line(fmt::format("  *transmittance = ({})NAN;", real));
    line("  return 0;");
    line("}");
    line("");
  }

  line(fmt::format("{}{}{} {{", qualifiers, *qualifiers ? " " : "", lanes ? lanes_signature() : trace_signature()));
  // A fit in the pupil and angle variables (InputVariables) checks the ray as given, then
  // changes to them: the polynomials below are functions of x, y, dx, dy.
  const bool changed = plan.input.pupil_angle;
  const std::string ray = changed ? "ray_" : "";
  for (int v = 0; v < 4; ++v) line(fmt::format("  const {} {}{} = in[{}];", real, ray, kVariableNames[v], v));
  if (nv == 5) line(fmt::format("  const {} dl = in[4] - {};", real, src.literal(lens.wavelength_nm)));
  line("");
  line("  // The input must be a ray.");
  // v - v == 0 exactly when v is finite (NaN and infinities give NaN): plain arithmetic, which
  // vectorises where a call to isfinite() may not.
  std::string finite = is_finite(ray + "x") + " && " + is_finite(ray + "y") + " && " + is_finite(ray + "dx") + " && " +
                       is_finite(ray + "dy");
  if (nv == 5) finite += " && " + is_finite("dl");
  // Without early returns: every work item runs the same instructions, so an implementation
  // can vectorise across rays (PoCL on the CPU does); a blocked ray only clears `pass`.
  const std::string input_ok =
      fmt::format("({}) && {}dx * {}dx + {}dy * {}dy < {}", finite, ray, ray, ray, ray, src.literal(1.0));
  // The lanes form keeps `pass` as reals, 1 or 0 per lane: select() takes the comparisons'
  // integer vectors, whose type follows the real type (int or long lanes), so that the code
  // needs no name for it and a renderer may define the real type as it likes.
  auto clear_unless = [&](const std::string& condition, const std::string& indent) {
    if (lanes)
      line(fmt::format("{}pass = select(zero, pass, {});", indent, condition));
    else
      line(fmt::format("{}pass &= {};", indent, condition));
  };
  if (lanes) {
    line(fmt::format("  const {0} zero = ({0})({1}), one = ({0})({2});", real, src.literal(0.0), src.literal(1.0)));
    line(fmt::format("  {} pass = select(zero, one, {});", real, input_ok));
  } else {
    line(fmt::format("  int pass = {};", input_ok));
  }
  if (changed) {
    line("");
    line(fmt::format("  // The fit's variables: the ray on the entrance-pupil plane {} mm after the first vertex,",
                     number_literal(plan.input.pupil_mm)));
    line("  // and its direction scaled to its angle from the axis (asin(s)/s, by its series near the axis).");
    line(fmt::format("  const {} s2 = ray_dx * ray_dx + ray_dy * ray_dy, s = sqrt(s2);", real));
    line(fmt::format("  const {} to_pupil = {} / sqrt({} - s2);", real, src.literal(plan.input.pupil_mm),
                     src.literal(1.0)));
    line(fmt::format("  const {} g = s > {} ? asin(s) / s : {} + s2 * {};", real, src.literal(1e-4), src.literal(1.0),
                     src.literal(1.0 / 6.0)));
    const InputVariables& in = plan.input;
    if (!in.stretched()) {
      line(fmt::format("  const {} x = ray_x + to_pupil * ray_dx, y = ray_y + to_pupil * ray_dy;", real));
    } else {
      const double b = in.rim_stretch, b1 = 1 + b;
      line(fmt::format("  const {} pupil_x = ray_x + to_pupil * ray_dx, pupil_y = ray_y + to_pupil * ray_dy;", real));
      line(fmt::format("  // The pupil position stretched toward the rim of the domain ({} mm) by {} (InputVariables):",
                       number_literal(in.rim_mm), number_literal(b)));
      line("  // its squared radius q a^2 goes to t a^2, with q = (1 + b) t - b t^2.");
      line(fmt::format("  const {} rim_q = (pupil_x * pupil_x + pupil_y * pupil_y) * {};", real,
                       src.literal(1 / (in.rim_mm * in.rim_mm))));
      line(fmt::format("  const {} rim_k = sqrt({} / ({} + sqrt(fmax({} - {} * rim_q, {}))));", real, src.literal(2.0),
                       src.literal(b1), src.literal(b1 * b1), src.literal(4 * b), src.literal(0.0)));
      line(fmt::format("  const {} x = rim_k * pupil_x, y = rim_k * pupil_y;", real));
    }
    line(fmt::format("  const {} dx = g * ray_dx, dy = g * ray_dy;", real));
  }

  if (plan.symmetric) {
    line("");
    line("  // The lens is rotationally symmetric: every output depends on the invariants of the ray.");
    static const char* const kInvariants[3] = {"rho = x * x + y * y", "mu = dx * dx + dy * dy", "nu = x * dx + y * dy"};
    for (int v = 0; v < 3; ++v)
      if (plan.monomials[1 + v].used) line(fmt::format("  const {} {};", real, kInvariants[v]));
  }
  const char* what = plan.symmetric ? "invariant" : "variable";
  auto products = [&](std::size_t first, std::size_t last) {
    for (std::size_t i = first; i < last; ++i)
      line(fmt::format("  const {} {} = {} * {};", real, src.slot_name(i), src.slot_name(plan.monomials[i].parent),
                       src.slot_name(1 + plan.monomials[i].var)));
  };
  const std::size_t first = plan.first_product(), middle = first + plan.aperture_products;
  if (!plan.apertures.empty()) {
    line("");
    if (plan.aperture_products > 0) {
      line(fmt::format("  // The monomials of the aperture tests, each a lower one times one {}.", what));
      products(first, middle);
      line("");
    }
    if (plan.symmetric) {
      line("  // The aperture tests: the position on each surface, A (x, y) + B (dx, dy), within its radius:");
      line("  // |A (x, y) + B (dx, dy)|^2 = A^2 rho + 2 A B nu + B^2 mu (NaN fails).");
    } else {
      line("  // The aperture tests: the ray's position on each surface within its radius (NaN fails).");
    }
    for (std::size_t a = 0; a < plan.apertures.size(); ++a) {
      const PlanAperture& ap = plan.apertures[a];
      const bool obscured = ap.obscuration > 0;
      line(fmt::format("  {{  // aperture {}: surface {} ({}), radius {} mm{}", a, ap.surface, ap.stop ? "stop" : "rim",
                       number_literal(ap.radius),
                       obscured ? ", central obscuration " + number_literal(ap.obscuration) + " mm" : ""));
      const std::string r2 = src.literal(ap.radius * ap.radius);
      std::string position2;
      if (plan.symmetric) {
        line(fmt::format("    const {} a = {};", real, src.sum(ap.a, "        ")));
        line(fmt::format("    const {} b = {};", real, src.sum(ap.b, "        ")));
        position2 = fmt::format("a * a * rho + {} * a * b * nu + b * b * mu", src.literal(2.0));
      } else {
        line(fmt::format("    const {} ax = {};", real, src.sum(ap.a, "        ")));
        line(fmt::format("    const {} ay = {};", real, src.sum(ap.b, "        ")));
        position2 = "ax * ax + ay * ay";
      }
      if (obscured) {
        // The obscuration is the inner test on the same position: outside the disc, inside the rim.
        line(fmt::format("    const {} r2 = {};", real, position2));
        clear_unless(fmt::format("r2 <= {}", r2), "    ");
        clear_unless(fmt::format("r2 >= {}", src.literal(ap.obscuration * ap.obscuration)), "    ");
      } else {
        clear_unless(fmt::format("{} <= {}", position2, r2), "    ");
      }
      line("  }");
    }
  }
  if (plan.monomials.size() > middle) {
    line("");
    line(fmt::format("  // The {}monomials of the outputs, each a lower one times one {}.",
                     plan.aperture_products > 0 ? "other " : "", what));
    products(middle, plan.monomials.size());
  }

  line("");
  line("  // The outputs: position and direction on the output plane, and the transmittance.");
  if (plan.symmetric) {
    static const char* const kCoefficients[4] = {"pa", "pb", "da", "db"};
    for (int k = 0; k < 4; ++k)
      line(fmt::format("  const {} {} = {};", real, kCoefficients[k], src.sum(plan.outputs[k], "        ")));
    line(fmt::format("  const {} out_x = pa * x + pb * dx;", real));
    line(fmt::format("  const {} out_y = pa * y + pb * dy;", real));
    line(fmt::format("  const {} out_dx = da * x + db * dx;", real));
    line(fmt::format("  const {} out_dy = da * y + db * dy;", real));
    line(fmt::format("  const {} out_t = {};", real, src.sum(plan.outputs[4], "        ")));
  } else {
    static const char* const kOutputs[4] = {"out_x", "out_y", "out_dx", "out_dy"};
    for (int k = 0; k < 4; ++k)
      line(fmt::format("  const {} {} = {};", real, kOutputs[k], src.sum(plan.outputs[k], "      ")));
    line(fmt::format("  const {} out_t = {};", real, src.sum(plan.outputs[4], "      ")));
  }
  // A blocked or non-finite ray is NaN, else the outputs.
  const std::string output_finite = fmt::format("{} && {} && {} && {} && {}", is_finite("out_x"), is_finite("out_y"),
                                                is_finite("out_dx"), is_finite("out_dy"), is_finite("out_t"));
  if (lanes) {
    // select(a, b, mask) is b in the lanes whose mask is set (-1), a elsewhere.
    clear_unless(fmt::format("({}) && out_dx * out_dx + out_dy * out_dy < {}", output_finite, src.literal(1.0)), "  ");
    line(fmt::format("  const {} blocked = ({})(NAN);", real, real));
    static const char* const kOut[5] = {"out[0]", "out[1]", "out[2]", "out[3]", "*transmittance"};
    static const char* const kValue[5] = {"out_x", "out_y", "out_dx", "out_dy", "out_t"};
    for (int k = 0; k < 5; ++k) line(fmt::format("  {} = select(blocked, {}, pass == one);", kOut[k], kValue[k]));
    line("  return pass;");
    line("}");
    line("");
    return;
  }
  line(fmt::format("  if (!pass || !({}) ||", output_finite));
  line(fmt::format("      out_dx * out_dx + out_dy * out_dy >= {})", src.literal(1.0)));
  line(fmt::format("    return {}_blocked(out, transmittance);", p));
  line("  out[0] = out_x;");
  line("  out[1] = out_y;");
  line("  out[2] = out_dx;");
  line("  out[3] = out_dy;");
  line("  *transmittance = out_t;");
  line("  return 1;");
  line("}");
  line("");
}

void Generator::lane_types() {
  line(fmt::format("// The lanes form: {0}_LANES rays per work item (2, 4, 8 or 16; default 16, one AVX-512", P));
  line("// vector of floats).");
  line(fmt::format("#ifndef {}_LANES", P));
  line(fmt::format("#define {}_LANES 16", P));
  line("#endif");
  line(fmt::format("#define {0}_CAT_(a, b) a##b", P));
  line(fmt::format("#define {0}_CAT(a, b) {0}_CAT_(a, b)", P));
  line(fmt::format("#define {0}_REALV {0}_CAT({0}_REAL, {0}_LANES)", P));
  line("");
}

void Generator::lane_kernels() {
  // Both kernels: work item g traces rays LANES g .. LANES g + LANES - 1; a last, partial group
  // is traced one ray at a time, so that no lane reads or writes past n_rays.
  auto kernel = [&](const char* name, const char* layout, const std::string& load, const std::string& store) {
    line(layout);
    line(lanes_kernel_signature(name) + " {");
    line("  const size_t g = get_global_id(0), n = n_rays > 0 ? (size_t)n_rays : 0;");
    line(fmt::format("  const size_t first = g * {}_LANES;", P));
    line("  if (first >= n) return;");
    line(fmt::format("  if (first + {}_LANES <= n) {{", P));
    line(fmt::format("    {0}_REALV in[5], out[4], transmittance;", P));
    line(load);
    line(fmt::format("    const {0}_REALV flag = {1}_trace_lanes(in, out, &transmittance);", P, p));
    line(store);
    line("    return;");
    line("  }");
    line(fmt::format("  for (size_t i = first; i < n; ++i) {{"));
    line(fmt::format("    {} in[5], out[4], transmittance;", R));
    line(std::string(name) == "trace_soa" ? "    for (int k = 0; k < 5; ++k) in[k] = rays_in[k * n + i];"
                                          : "    for (int k = 0; k < 5; ++k) in[k] = rays_in[5 * i + k];");
    line(fmt::format("    const int valid = {}_trace(in, out, &transmittance);", p));
    line(fmt::format("    const {} o[6] = {{out[0], out[1], out[2], out[3], transmittance, valid ? {} : {}}};", R,
                     src.literal(1.0), src.literal(0.0)));
    line(std::string(name) == "trace_soa" ? "    for (int k = 0; k < 6; ++k) rays_out[k * n + i] = o[k];"
                                          : "    for (int k = 0; k < 6; ++k) rays_out[6 * i + k] = o[k];");
    line("  }");
    line("}");
    line("");
  };
  const std::string vload = fmt::format("{}_CAT(vload, {}_LANES)", P, P),
                    vstore = fmt::format("{}_CAT(vstore, {}_LANES)", P, P);
  kernel("trace_soa",
         "// Structure of arrays: rays_in holds 5 planes of n_rays reals (all x, then all y, dx, dy, lambda_nm),\n"
         "// rays_out 6 (x, y, dx, dy, transmittance, valid = 1 or 0).",
         fmt::format("    for (int k = 0; k < 5; ++k) in[k] = {}(g, rays_in + k * n);", vload),
         fmt::format("    for (int k = 0; k < 4; ++k) {}(out[k], g, rays_out + k * n);\n"
                     "    {}(transmittance, g, rays_out + 4 * n);\n"
                     "    {}(flag, g, rays_out + 5 * n);",
                     vstore, vstore, vstore));
  // Interleaved rays: one ray's reals apart in memory, one lane apart in the vectors. With 16
  // lanes and a clang-based compiler (PoCL, and most), whole vectors are loaded and transposed by
  // shuffles (permutes); otherwise through private arrays, at about 60 % of the speed.
  std::string load16, store16;
  for (const std::string& l : transpose16(5, true, P + "_REALV", "loaded", "in")) load16 += l + "\n";
  for (const std::string& l : transpose16(6, false, P + "_REALV", "results", "stored")) store16 += l + "\n";
  kernel("trace_rays_lanes", "// Interleaved as lens_trace_rays (5 reals per ray in, 6 out), LANES rays per work item.",
         fmt::format("#if {1}_LANES == 16 && defined(__clang__)\n"
                     "    {1}_REALV loaded[5];\n"
                     "    for (int v = 0; v < 5; ++v) loaded[v] = vload16(v, rays_in + 5 * first);\n"
                     "{3}"
                     "#else\n"
                     "    {0} lanes_in[5][{1}_LANES];\n"
                     "    for (int j = 0; j < {1}_LANES; ++j)\n"
                     "      for (int k = 0; k < 5; ++k) lanes_in[k][j] = rays_in[5 * (first + j) + k];\n"
                     "    for (int k = 0; k < 5; ++k) in[k] = {2}(0, lanes_in[k]);\n"
                     "#endif",
                     R, P, vload, load16),
         fmt::format("#if {1}_LANES == 16 && defined(__clang__)\n"
                     "    {1}_REALV stored[6];\n"
                     "    const {1}_REALV results[6] = {{out[0], out[1], out[2], out[3], transmittance, flag}};\n"
                     "{3}"
                     "    for (int v = 0; v < 6; ++v) vstore16(stored[v], v, rays_out + 6 * first);\n"
                     "#else\n"
                     "    {0} lanes_out[6][{1}_LANES];\n"
                     "    for (int k = 0; k < 4; ++k) {2}(out[k], 0, lanes_out[k]);\n"
                     "    {2}(transmittance, 0, lanes_out[4]);\n"
                     "    {2}(flag, 0, lanes_out[5]);\n"
                     "    for (int j = 0; j < {1}_LANES; ++j)\n"
                     "      for (int k = 0; k < 6; ++k) rays_out[6 * (first + j) + k] = lanes_out[k][j];\n"
                     "#endif",
                     R, P, vstore, store16));
}

void Generator::batch_function(bool ghost) {
  const bool loops = spelling.target == Target::c;
  const std::string in = loops ? "    " : "  ";  // the body's indent: inside the loop in C
  line(fmt::format(
      "// One {} per ray: 5 reals in (x, y, dx, dy, lambda_nm), 6 out (x, y, dx, dy, transmittance, valid){}.",
      spelling.target == Target::opencl ? "work item"
      : loops                           ? "iteration"
                                        : "thread",
      ghost ? ", through one ghost" : ""));
  line(batch_signature(ghost) + " {");
  line(spelling.batch_index);
  line(fmt::format("{}{} in[5], out[4], transmittance;", in, R));
  line(fmt::format("{}for (int k = 0; k < 5; ++k) in[k] = rays_in[5 * i + k];", in));
  if (ghost)
    line(fmt::format("{}const int valid = {}_ghost_trace(ghost, in, out, &transmittance);", in, p));
  else
    line(fmt::format("{}const int valid = {}_trace(in, out, &transmittance);", in, p));
  line(fmt::format("{}{}{}* o = rays_out + 6 * i;", in, spelling.buffer_space, R));
  line(fmt::format("{}for (int k = 0; k < 4; ++k) o[k] = out[k];", in));
  line(fmt::format("{}o[4] = transmittance;", in));
  line(fmt::format("{}o[5] = valid ? {} : {};", in, src.literal(1.0), src.literal(0.0)));
  if (*spelling.batch_close) line(spelling.batch_close);
  line("}");
}

void Generator::ghost_functions() {
  // Each ghost's trace, generated as PREFIX_trace is from its own plan, under its own name.
  for (const CompiledGhost& ghost : lens.ghosts) {
    const EvalPlan ghost_plan = make_eval_plan(ghost.system, options.use_symmetry);
    Generator g(ghost.system, ghost_plan, spelling, options, p);
    g.p = fmt::format("{}_ghost_{}_{}", p, ghost.path.first, ghost.path.second);
    g.P = P;
    g.R = R;
    g.qualifiers = spelling.helper;
    g.line(fmt::format("// The ghost reflected at surface {}, then at surface {}: degree {}, {} monomial products.",
                       ghost.path.first, ghost.path.second, ghost.system.degree, ghost_plan.num_products()));
    g.trace_function();
    out += g.out;
  }
  line("// The ghosts' paths (reflected at surfaces[0] = j, then at surfaces[1] = i) and intensities on the");
  line("// axis ray, against the direct image's ~1.");
  line(fmt::format("{}{}{} {{", spelling.entry, *spelling.entry ? " " : "", ghost_path_signature()));
  line("  switch (ghost) {");
  for (std::size_t g = 0; g < lens.ghosts.size(); ++g) {
    const CompiledGhost& ghost = lens.ghosts[g];
    line(fmt::format("    case {}: surfaces[0] = {}; surfaces[1] = {}; *intensity = {}; return 1;", g, ghost.path.first,
                     ghost.path.second, src.literal(ghost.intensity)));
  }
  line("  }");
  line("  return 0;");
  line("}");
  line("");
  line("// One ghost's trace, by its number.");
  line(fmt::format("{}{}{} {{", spelling.entry, *spelling.entry ? " " : "", ghost_trace_signature()));
  line("  switch (ghost) {");
  for (std::size_t g = 0; g < lens.ghosts.size(); ++g)
    line(fmt::format("    case {}: return {}_ghost_{}_{}_trace(in, out, transmittance);", g, p,
                     lens.ghosts[g].path.first, lens.ghosts[g].path.second));
  line("  }");
  line(fmt::format("  return {}_blocked(out, transmittance);", p));
  line("}");
  line("");
  batch_function(true);
}

/// `#define PU_GHOST_COUNT K`, for a lens with ghosts.
std::string ghost_count_macro(const CompiledLens& lens, const std::string& P) {
  if (lens.ghosts.empty()) return "";
  return fmt::format("#define {}_GHOST_COUNT {}\n", P, lens.ghosts.size());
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

std::vector<EmittedFile> emit_target(const CompiledLens& lens, Target target, const EmitOptions& options) {
  const Spelling& spelling = spelling_of(target);
  check_storable(lens, lens.name.empty() ? fmt::format("emit {}", spelling.name)
                                         : fmt::format("emit {} of {}", spelling.name, lens.name));
  if (!options.prefix.empty() && !is_identifier(options.prefix))
    throw Error("prefix", fmt::format("'{}' is not an identifier: use a-z, 0-9 and _, not starting with a digit",
                                      options.prefix));
  const std::string prefix = options.prefix.empty() ? sanitize_identifier(lens.name) : options.prefix;
  const EvalPlan plan = make_eval_plan(lens, options.use_symmetry);
  Generator g(lens, plan, spelling, options, prefix);
  g.header_comment();
  switch (target) {
    case Target::opencl:
      g.real_type();
      g.out += ghost_count_macro(lens, g.P);
      g.line("");
      g.lane_types();
      g.trace_function();
      g.batch_function();
      g.line("");
      g.trace_function(true);
      g.lane_kernels();
      if (!lens.ghosts.empty()) g.ghost_functions();
      return {{".cl", g.out + emit_sampling(lens, spelling, prefix, g.P, options.use_symmetry)}};
    case Target::cuda:
      g.line("#pragma once");
      g.line("#include <math.h>");
      g.line("");
      g.real_type();
      g.out += ghost_count_macro(lens, g.P);
      g.line("");
      g.trace_function();
      g.batch_function();
      if (!lens.ghosts.empty()) g.ghost_functions();
      return {{".cuh", g.out + emit_sampling(lens, spelling, prefix, g.P, options.use_symmetry)}};
    case Target::c: {
      // The header: the types and declarations; the source: the same code as the other targets.
      const std::string guard = g.P + "_POLYOPT_H";
      const std::string comment = g.out;
      g.line(fmt::format("#ifndef {}", guard));
      g.line(fmt::format("#define {}", guard));
      g.line("");
      g.real_type();
      g.out += ghost_count_macro(lens, g.P);
      g.line(fmt::format("#ifndef {}_RESTRICT", g.P));
      g.line("#ifdef __cplusplus");
      g.line(fmt::format("#define {}_RESTRICT __restrict", g.P));
      g.line("#else");
      g.line(fmt::format("#define {}_RESTRICT restrict", g.P));
      g.line("#endif");
      g.line("#endif");
      g.line("");
      g.line("#ifdef __cplusplus");
      g.line("extern \"C\" {");
      g.line("#endif");
      g.line(g.trace_signature() + ";");
      g.line(g.batch_signature() + ";");
      if (!lens.ghosts.empty()) {
        g.line(g.ghost_trace_signature() + ";");
        g.line(g.ghost_path_signature() + ";");
        g.line(g.batch_signature(true) + ";");
      }
      g.out += sampling_declarations(lens, spelling, prefix, g.P);
      g.line("#ifdef __cplusplus");
      g.line("}");
      g.line("#endif");
      g.line("");
      g.line(fmt::format("#endif  // {}", guard));
      EmittedFile header{".h", g.out};
      g.out = comment;
      g.line(fmt::format("#include \"{}\"", options.c_header_name.empty() ? prefix + ".h" : options.c_header_name));
      g.line("");
      // Type-generic sqrt and asin: a float build calls sqrtf and asinf, not the double ones.
      g.line("#include <math.h>");
      g.line("#include <tgmath.h>");
      g.line("");
      g.trace_function();
      g.batch_function();
      if (!lens.ghosts.empty()) g.ghost_functions();
      return {header, {".c", g.out + emit_sampling(lens, spelling, prefix, g.P, options.use_symmetry)}};
    }
  }
  return {};
}

std::string emit_opencl(const CompiledLens& lens, const EmitOptions& options) {
  return emit_target(lens, Target::opencl, options).front().text;
}

}  // namespace polyopt
