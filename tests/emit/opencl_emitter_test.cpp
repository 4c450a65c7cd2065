#include "emit/opencl_emitter.h"
#include "compile/prescription.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <algorithm>
#include <cstdint>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "base/error.h"
#include "compile/ray_set.h"
#include "device/opencl_host.h"

namespace polyopt {
namespace {

// Every monomial of degree <= `degree` in `nv` variables, in no particular order.
void all_monomials(int nv, int degree, std::vector<std::vector<int>>& out, std::vector<int> e = {}) {
  if (static_cast<int>(e.size()) == nv) {
    out.push_back(e);
    return;
  }
  int used = 0;
  for (int x : e) used += x;
  for (int k = 0; k + used <= degree; ++k) {
    std::vector<int> next = e;
    next.push_back(k);
    all_monomials(nv, degree, out, next);
  }
}

// Input scales: x, y up to 3 mm, dx, dy up to 0.3, lambda - lambda0 up to 100 nm. A coefficient
// is a random number over the term's scale, so that every term is of order 1 on the inputs.
double scale_of(const std::vector<int>& e) {
  static const double scale[5] = {3, 3, 0.3, 0.3, 100};
  double s = 1;
  for (std::size_t v = 0; v < e.size(); ++v) s *= std::pow(scale[v], e[v]);
  return s;
}

SparsePoly random_poly(int nv, const std::vector<std::vector<int>>& monomials, std::mt19937& rng, double density) {
  std::uniform_real_distribution<double> u(-1, 1), keep(0, 1);
  SparsePoly p;
  p.num_vars = nv;
  for (const auto& e : monomials) {
    if (keep(rng) > density) continue;
    p.coefficients.push_back(u(rng) / scale_of(e));
    for (int x : e) p.exponents.push_back(static_cast<std::uint8_t>(x));
  }
  return p;
}

void add_term(SparsePoly& p, double c, std::vector<int> e) {
  e.resize(p.num_vars, 0);
  for (std::size_t t = 0; t < p.num_terms(); ++t)
    if (std::equal(e.begin(), e.end(), p.term_exponents(t))) {
      p.coefficients[t] += c;
      return;
    }
  p.coefficients.push_back(c);
  for (int x : e) p.exponents.push_back(static_cast<std::uint8_t>(x));
}

SparsePoly linear(int nv, std::vector<double> c) {  // c[v] * x_v
  SparsePoly p;
  p.num_vars = nv;
  for (int v = 0; v < nv; ++v) {
    if (c[v] == 0) continue;
    p.coefficients.push_back(c[v]);
    for (int w = 0; w < nv; ++w) p.exponents.push_back(w == v);
  }
  return p;
}

// A lens with random polynomials of degree 3: main and modulation with the given density of
// terms, two apertures that block part of the test rays.
CompiledLens test_lens(int nv, double density, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::vector<int>> monomials;
  all_monomials(nv, 3, monomials);
  CompiledLens lens;
  lens.name = "Test Lens";
  lens.num_vars = nv;
  lens.degree = 3;
  lens.wavelength_nm = 550;
  lens.image_distance_mm = 40;
  for (auto& p : lens.main) p = random_poly(nv, monomials, rng, density);
  for (int i : {2, 3})  // directions well inside the unit circle
    for (double& c : lens.main[i].coefficients) c *= 0.05;
  lens.modulation = random_poly(nv, monomials, rng, density);
  add_term(lens.modulation, 2.0, {});  // keeps it away from 0
  // The stop: x + 4 dx plus a few cubic terms, radius 3.5 mm; a rim further on, radius 5 mm.
  Aperture stop;
  stop.surface = 3;
  stop.stop = true;
  stop.radius = 3.5;
  stop.x = linear(nv, {1, 0, 4, 0, 0});
  stop.y = linear(nv, {0, 1, 0, 4, 0});
  add_term(stop.x, 0.01, {1, 2});
  Aperture rim;
  rim.surface = 5;
  rim.radius = 5;
  rim.x = linear(nv, {0.8, 0, 9, 0, 0});
  rim.y = linear(nv, {0, 0.8, 0, 9, 0});
  lens.apertures = {stop, rim};
  return lens;
}

struct Reference {
  bool valid = false;
  bool near_edge = false;    // an aperture test within float resolution of its edge
  double out[5] = {};        // x, y, dx, dy, transmittance
  double magnitude[5] = {};  // sum of |terms|, the scale of the rounding errors
};

double abs_evaluate(const SparsePoly& p, const double* x) {
  double sum = 0;
  for (std::size_t t = 0; t < p.num_terms(); ++t) {
    double m = std::fabs(p.coefficients[t]);
    for (int v = 0; v < p.num_vars; ++v)
      for (int k = 0; k < p.term_exponents(t)[v]; ++k) m *= std::fabs(x[v]);
    sum += m;
  }
  return sum;
}

Reference reference(const CompiledLens& lens, const double in[5]) {
  Reference r;
  const double x[5] = {in[0], in[1], in[2], in[3], in[4] - lens.wavelength_nm};
  r.valid = x[2] * x[2] + x[3] * x[3] < 1;
  for (int v = 0; v < lens.num_vars; ++v) r.valid = r.valid && std::isfinite(x[v]);
  for (const Aperture& ap : lens.apertures) {
    if (!r.valid) break;
    const double px = ap.x.evaluate(x), py = ap.y.evaluate(x), r2 = ap.radius * ap.radius;
    const double o2 = ap.obscuration * ap.obscuration, p2 = px * px + py * py;
    r.valid = p2 <= r2 && (o2 == 0 || p2 >= o2);
    r.near_edge = r.near_edge || std::fabs(p2 - r2) < 1e-4 * r2 || (o2 > 0 && std::fabs(p2 - o2) < 1e-4 * r2);
  }
  for (int i = 0; i < 4; ++i) {
    r.out[i] = lens.main[i].evaluate(x);
    r.magnitude[i] = abs_evaluate(lens.main[i], x);
  }
  r.out[4] = lens.modulation.evaluate(x);
  r.magnitude[4] = abs_evaluate(lens.modulation, x);
  const double d2 = r.out[2] * r.out[2] + r.out[3] * r.out[3];
  if (r.valid) r.near_edge = r.near_edge || std::fabs(d2 - 1) < 1e-4;
  r.valid = r.valid && d2 < 1;
  return r;
}

// The definitions of shared monomials: "const P_REAL m_a_b_c_d = parent * variable;".
struct Definition {
  std::vector<int> e, parent;
  std::string variable;
  std::size_t position;
};

std::vector<int> exponents_of(const std::string& operand, int nv) {
  static const std::map<std::string, int> variables = {{"x", 0}, {"y", 1}, {"dx", 2}, {"dy", 3}, {"dl", 4}};
  std::vector<int> e(nv, 0);
  const auto v = variables.find(operand);
  if (v != variables.end()) {
    e[v->second] = 1;
    return e;
  }
  std::istringstream in(operand.substr(2));  // after "m_"
  std::string part;
  for (int i = 0; i < nv && std::getline(in, part, '_'); ++i) e[i] = std::stoi(part);
  return e;
}

std::vector<Definition> definitions(const std::string& source, const std::string& real, int nv) {
  std::vector<Definition> out;
  const std::regex def("  const " + real + " (m(?:_[0-9]+)+) = (m(?:_[0-9]+)+|x|y|dx|dy|dl) \\* (x|y|dx|dy|dl);");
  for (auto it = std::sregex_iterator(source.begin(), source.end(), def); it != std::sregex_iterator(); ++it) {
    Definition d;
    d.e = exponents_of((*it)[1].str(), nv);
    d.parent = exponents_of((*it)[2].str(), nv);
    d.variable = (*it)[3].str();
    d.position = static_cast<std::size_t>(it->position(0));
    out.push_back(d);
  }
  return out;
}

std::set<std::vector<int>> used_monomials(const CompiledLens& lens) {
  std::set<std::vector<int>> used;
  auto add = [&](const SparsePoly& p) {
    for (std::size_t t = 0; t < p.num_terms(); ++t) {
      if (p.coefficients[t] == 0) continue;
      std::vector<int> e(p.term_exponents(t), p.term_exponents(t) + p.num_vars);
      int d = 0;
      for (int x : e) d += x;
      if (d >= 2) used.insert(e);
    }
  };
  for (const auto& p : lens.main) add(p);
  add(lens.modulation);
  for (const auto& ap : lens.apertures) {
    add(ap.x);
    add(ap.y);
  }
  return used;
}

std::size_t count_of(const std::string& haystack, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t at = haystack.find(needle); at != std::string::npos; at = haystack.find(needle, at + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("opencl: sanitize_identifier", "[opencl]") {
  CHECK(sanitize_identifier("Double Gauss 50mm") == "double_gauss_50mm");
  CHECK(sanitize_identifier("50mm f/1.4") == "lens_50mm_f_1_4");
  CHECK(sanitize_identifier("Zeiss--Planar_") == "zeiss_planar");
  CHECK(sanitize_identifier("  a__b  ") == "a_b");
  CHECK(sanitize_identifier("Objectif à bascule") == "objectif_bascule");
  CHECK(sanitize_identifier("") == "lens");
  CHECK(sanitize_identifier("---") == "lens");
}

TEST_CASE("opencl: the prefix names every entry point; a bad prefix is an Error", "[opencl]") {
  const CompiledLens lens = test_lens(4, 0.3, 1);
  const std::string source = emit_opencl(lens);
  CHECK(
      source.find(
          "int test_lens_trace(const TEST_LENS_REAL in[5], TEST_LENS_REAL out[4], TEST_LENS_REAL* transmittance) {") !=
      std::string::npos);
  CHECK(
      source.find("__kernel void test_lens_trace_rays(__global const TEST_LENS_REAL* rays_in, __global TEST_LENS_REAL* "
                  "rays_out, int n_rays) {") != std::string::npos);
  CHECK(source.find("#ifndef TEST_LENS_REAL\n#define TEST_LENS_REAL float\n#endif") != std::string::npos);
  CHECK(source.find("cl_khr_fp64") == std::string::npos);
  EmitOptions options;
  options.prefix = "my_lens2";
  CHECK(emit_opencl(lens, options).find("int my_lens2_trace(const MY_LENS2_REAL in[5]") != std::string::npos);
  for (const char* bad : {"2lens", "Lens", "a-b", "a b"}) {
    options.prefix = bad;
    try {
      emit_opencl(lens, options);
      FAIL("no error for prefix " << bad);
    } catch (const Error& e) {
      CHECK(std::string(e.what()) ==
            std::string("prefix: '") + bad + "' is not an identifier: use a-z, 0-9 and _, not starting with a digit");
    }
  }
  options.prefix.clear();
  options.double_precision = true;
  const std::string dp = emit_opencl(lens, options);
  CHECK(dp.find(
            "#pragma OPENCL EXTENSION cl_khr_fp64 : enable\n#ifndef TEST_LENS_REAL\n#define TEST_LENS_REAL double\n") !=
        std::string::npos);
}

TEST_CASE("opencl: the output is deterministic", "[opencl]") {
  const CompiledLens lens = test_lens(5, 0.5, 2);
  CHECK(emit_opencl(lens) == emit_opencl(lens));
  CHECK(emit_opencl(test_lens(5, 0.5, 2)) == emit_opencl(lens));
}

TEST_CASE("opencl: every monomial is computed exactly once, from a lower one", "[opencl]") {
  for (int nv : {4, 5}) {
    for (double density : {0.15, 0.5, 1.0}) {
      INFO("num_vars " << nv << ", density " << density);
      const CompiledLens lens = test_lens(nv, density, 3);
      // The trace function; the aperture sampler after it has its own monomials (checked below).
      const std::string emitted = emit_opencl(lens);
      const std::size_t sampler = emitted.find("// ---- Aperture sampling");
      const std::string source = emitted.substr(0, sampler);
      const std::vector<Definition> defs = definitions(source, "TEST_LENS_REAL", nv);
      // Each defined once; each a lower one (a variable, or defined before) times one variable.
      std::map<std::vector<int>, std::size_t> defined;
      for (const Definition& d : defs) {
        INFO("monomial " << Catch::Detail::stringify(d.e));
        CHECK(defined.emplace(d.e, d.position).second);
        std::vector<int> e = d.parent;
        const std::vector<int> var = exponents_of(d.variable, nv);
        for (int v = 0; v < nv; ++v) e[v] += var[v];
        CHECK(e == d.e);
        int parent_degree = 0;
        for (int x : d.parent) parent_degree += x;
        if (parent_degree >= 2) {
          const auto parent = defined.find(d.parent);
          REQUIRE(parent != defined.end());
          CHECK(parent->second < d.position);
        }
      }
      // Every monomial a polynomial uses is defined, and nothing is defined that is not used.
      const std::set<std::vector<int>> used = used_monomials(lens);
      for (const auto& e : used) CHECK(defined.count(e) == 1);
      std::set<std::vector<int>> parents;
      for (const Definition& d : defs) parents.insert(d.parent);
      for (const auto& entry : defined) CHECK((used.count(entry.first) + parents.count(entry.first)) > 0);
      // A dense polynomial needs exactly its monomials of degree 2 and 3: no extra products.
      if (density == 1.0) CHECK(defs.size() == (nv == 4 ? 10u + 20u : 15u + 35u));
      // Each name is assigned once: "m_..._ =" appears once per definition in the one-ray
      // function, and once more in its lanes form (the same code on vectors).
      const std::string one_ray = source.substr(0, source.find("static inline TEST_LENS_REALV test_lens_trace_lanes("));
      REQUIRE(one_ray.size() < source.size());
      for (const auto& entry : defined) {
        std::string name = "m";
        for (int x : entry.first) name += "_" + std::to_string(x);
        CHECK(count_of(one_ray, " " + name + " = ") == 1);
        CHECK(count_of(source, " " + name + " = ") == 2);
      }
      // The sampler's Newton system computes each of its monomials once too, values and
      // derivatives sharing them.
      if (sampler != std::string::npos) {
        const std::size_t begin = emitted.find("_sample_system(", sampler);
        REQUIRE(begin != std::string::npos);
        const std::string system = emitted.substr(begin, emitted.find("\n}\n", begin) - begin);
        const std::vector<Definition> sampler_defs = definitions(system, "TEST_LENS_REAL", nv);
        CHECK_FALSE(sampler_defs.empty());
        std::set<std::vector<int>> once;
        for (const Definition& d : sampler_defs) CHECK(once.insert(d.e).second);
      }
    }
  }
}

TEST_CASE("opencl: apertures are tested in order, without branches, before the outputs; zero terms are skipped",
          "[opencl]") {
  CompiledLens lens = test_lens(4, 0.5, 4);
  lens.main[0].coefficients[0] = 0;
  const std::string source = emit_opencl(lens);
  const std::size_t first_test = source.find("pass &= ax * ax + ay * ay <= TEST_LENS_LITERAL(12.25);");
  const std::size_t second_test = source.find("pass &= ax * ax + ay * ay <= TEST_LENS_LITERAL(25.0);");
  REQUIRE(first_test != std::string::npos);
  REQUIRE(second_test != std::string::npos);
  CHECK(first_test < second_test);
  CHECK(second_test < source.find("const TEST_LENS_REAL out_x ="));
  CHECK(source.find("      out_dx * out_dx + out_dy * out_dy >= TEST_LENS_LITERAL(1.0))\n"
                    "    return test_lens_blocked(out, transmittance);") != std::string::npos);
  // One exit for blocked rays, after everything is computed: no branch splits the work items.
  CHECK(count_of(source, "return test_lens_blocked(out, transmittance);") == 1);
  // The aperture polynomials here are of degree <= 3 with x y^2: its product comes first.
  CHECK(source.find("const TEST_LENS_REAL m_1_2_0_0 =") < first_test);
  CHECK(source.find("TEST_LENS_LITERAL(0.0) *") == std::string::npos);
}

TEST_CASE("opencl: float kernels have only float literals", "[opencl]") {
  const std::string source = emit_opencl(test_lens(5, 0.6, 5));
  // Strip the comments and the literal macro's uses; no floating literal may be left.
  std::string code = std::regex_replace(source, std::regex("//[^\n]*"), "");
  code = std::regex_replace(code, std::regex("TEST_LENS_LITERAL\\([-+0-9.e]+\\)"), "L");
  CHECK_FALSE(std::regex_search(code, std::regex("[0-9]\\.[0-9]|[0-9]e[-+]?[0-9]|\\.[0-9]")));
  CHECK(code.find("double") == std::string::npos);
  CHECK(source.find("#define TEST_LENS_LITERAL(v) v##f") != std::string::npos);
  // Literals are written in full (shortest round trip) with a '.' or an exponent.
  CHECK(source.find("TEST_LENS_LITERAL(550.0)") != std::string::npos);
}

TEST_CASE("opencl: the lens name cannot break out of the header comment", "[opencl]") {
  CompiledLens lens = test_lens(4, 0.2, 6);
  lens.name = "evil\n#error injected\\";
  const std::string source = emit_opencl(lens);
  CHECK(source.find("\n#error") == std::string::npos);
  CHECK(source.find("\"evil\\x0a#error injected\\\"") != std::string::npos);
  CHECK(source.find("int evil_error_injected_trace(") != std::string::npos);
}

TEST_CASE("opencl: the kernel builds on PoCL and agrees with SparsePoly evaluation", "[opencl][pocl]") {
  OpenCLContext context;
  INFO("device: " << context.info().to_string());
  struct Variant {
    const char* what;
    bool double_precision;
    bool override_to_double;  // a float source with the real type defined as double before it
    double tolerance;
  };
  const Variant variants[] = {
      {"float", false, false, 1e-4}, {"double", true, false, 1e-12}, {"float overridden", false, true, 1e-12}};
  for (int nv : {4, 5}) {
    const CompiledLens lens = test_lens(nv, 0.6, 10 + nv);
    for (const Variant& variant : variants) {
      if ((variant.double_precision || variant.override_to_double) && !context.info().fp64) continue;
      INFO("num_vars " << nv << ", " << variant.what);
      EmitOptions options;
      options.double_precision = variant.double_precision;
      std::string source = emit_opencl(lens, options);
      if (variant.override_to_double)
        source =
            "#pragma OPENCL EXTENSION cl_khr_fp64 : enable\n#define TEST_LENS_REAL double\n"
            "#define TEST_LENS_LITERAL(v) v\n" +
            source;
      const bool dp = variant.double_precision || variant.override_to_double;
      // Warnings are errors (PoCL takes no -Wdouble-promotion: the float literals are checked above).
      Kernel kernel = context.kernel(source, "-Werror", "test_lens_trace_rays");

      // Random rays, a few of them invalid.
      std::mt19937 rng(99);
      std::uniform_real_distribution<double> pos(-3, 3), dir(-0.3, 0.3), lambda(450, 650);
      const int n = 1000;
      std::vector<double> rays(5 * n);
      for (int i = 0; i < n; ++i) {
        double* r = &rays[5 * i];
        r[0] = pos(rng), r[1] = pos(rng), r[2] = dir(rng), r[3] = dir(rng), r[4] = lambda(rng);
        if (i == 0) r[2] = 0.8, r[3] = 0.7;
        if (i == 1) r[1] = NAN;
        if (i == 2) r[4] = INFINITY;  // blocked only with 5 variables
        if (i == 3) r[2] = 1.0;
      }
      std::vector<float> rays_f(rays.begin(), rays.end());
      for (std::size_t k = 0; k < rays.size(); ++k) rays[k] = dp ? rays[k] : static_cast<double>(rays_f[k]);
      const std::size_t real_size = dp ? sizeof(double) : sizeof(float);
      DeviceBuffer in = dp ? context.upload(rays) : context.upload(rays_f);
      DeviceBuffer out = context.create_buffer(6 * n * real_size, CL_MEM_WRITE_ONLY);
      kernel.set_args(in, out, n);
      context.run(kernel, n + 7);  // more work items than rays: the extra ones do nothing
      std::vector<double> result(6 * n);
      if (dp) {
        result = context.read<double>(out, 6 * n);
      } else {
        const std::vector<float> f = context.read<float>(out, 6 * n);
        result.assign(f.begin(), f.end());
      }

      int passed = 0, blocked = 0;
      for (int i = 0; i < n; ++i) {
        const Reference ref = reference(lens, &rays[5 * i]);
        const double* got = &result[6 * i];
        INFO("ray " << i << ": in " << rays[5 * i] << " " << rays[5 * i + 1] << " " << rays[5 * i + 2] << " "
                    << rays[5 * i + 3] << " " << rays[5 * i + 4] << "; out " << got[0] << " " << got[1] << " " << got[2]
                    << " " << got[3] << " t " << got[4] << " valid " << got[5]);
        REQUIRE((got[5] == 1.0 || got[5] == 0.0));
        if (ref.near_edge) continue;
        REQUIRE((got[5] == 1.0) == ref.valid);
        if (!ref.valid) {
          ++blocked;
          for (int k = 0; k < 5; ++k) CHECK(std::isnan(got[k]));
          continue;
        }
        ++passed;
        for (int k = 0; k < 5; ++k) {
          INFO("output " << k << ": expected " << ref.out[k] << " (terms up to " << ref.magnitude[k] << ")");
          CHECK(std::fabs(got[k] - ref.out[k]) <= variant.tolerance * (ref.magnitude[k] + 1e-30));
        }
      }
      CHECK(passed > 100);
      CHECK(blocked > 100);
    }
  }
}

TEST_CASE("opencl: a central obscuration is the inner test of its aperture; the kernel blocks as the reference does",
          "[opencl][pocl]") {
  // The double Gauss with a disc of 40 % of the stop's radius on the stop and one of 3 mm on its
  // front face, over its standard rays (many of which meet a disc).
  Lens lens = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/double_gauss_50mm.json");
  for (Surface& s : lens.surfaces)
    if (s.stop) s.obscuration = 0.4 * s.semi_diameter;
  lens.surfaces[0].obscuration = 3;
  CompileOptions o;
  o.degree = 5;
  const CompiledLens c = compile_lens(lens, o);
  Lens without = lens;
  for (Surface& s : without.surfaces) s.obscuration = 0;
  const CompiledLens clear = compile_lens(without, o);  // to count the rays only a disc blocks
  const RaySet set = standard_rays(lens, ray_set_options_for(c, 1500));
  const int n = static_cast<int>(set.rays.size());
  std::vector<double> rays;
  for (const RayIn& r : set.rays)
    for (double v : {r.x, r.y, r.dx, r.dy, r.lambda_nm}) rays.push_back(v);
  OpenCLContext context;
  for (bool symmetric : {true, false})
    for (bool dp : {false, true}) {
      if (dp && !context.info().fp64) continue;
      INFO((symmetric ? "symmetric form" : "general form") << (dp ? ", double" : ", float"));
      EmitOptions options;
      options.use_symmetry = symmetric;
      options.double_precision = dp;
      const std::string source = emit_opencl(c, options);
      // The inner test reads the rim's position: one position sum per aperture, two tests.
      CHECK(count_of(source, "pass &= r2 >= ") == 2);
      CHECK(count_of(source, "central obscuration") >= 2);
      Kernel kernel = context.kernel(source, "-Werror", "double_gauss_50_mm_f_2_trace_rays");
      std::vector<float> rays_f(rays.begin(), rays.end());
      DeviceBuffer in = dp ? context.upload(rays) : context.upload(rays_f);
      DeviceBuffer out = context.create_buffer(6 * n * (dp ? sizeof(double) : sizeof(float)), CL_MEM_WRITE_ONLY);
      kernel.set_args(in, out, n);
      context.run(kernel, static_cast<std::size_t>(n));
      std::vector<double> result(6 * n);
      if (dp) {
        result = context.read<double>(out, 6 * n);
      } else {
        const std::vector<float> f = context.read<float>(out, 6 * n);
        result.assign(f.begin(), f.end());
      }
      int obscured = 0, compared = 0;
      for (int i = 0; i < n; ++i) {
        std::vector<double> ray(rays.begin() + 5 * i, rays.begin() + 5 * i + 5);
        if (!dp)
          for (double& v : ray) v = static_cast<double>(static_cast<float>(v));
        const Reference ref = reference(c, ray.data());
        if (ref.near_edge) continue;
        ++compared;
        INFO("ray " << i);
        CHECK((result[6 * i + 5] == 1.0) == ref.valid);
        if (!ref.valid && reference(clear, ray.data()).valid) ++obscured;
      }
      CHECK(compared > n / 20);
      CHECK(obscured > n / 20);
    }
}

TEST_CASE("opencl: rotationally symmetric lenses get the symmetric form, others the general one", "[opencl]") {
  const Lens symmetric = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/cooke_triplet.json");
  const Lens anamorphic = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/anamorphic.json");
  CompileOptions o;
  o.degree = 5;
  const std::string a = emit_opencl(compile_lens(symmetric, o));
  CHECK(a.find("const COOKE_TRIPLET_100_MM_F_3_5_REAL rho = x * x + y * y;") != std::string::npos);
  CHECK(a.find("out_x = pa * x + pb * dx;") != std::string::npos);
  EmitOptions general;
  general.use_symmetry = false;
  const std::string b = emit_opencl(compile_lens(symmetric, o), general);
  CHECK(b.find(" rho = ") == std::string::npos);
  const std::string c = emit_opencl(compile_lens(anamorphic, o));
  CHECK(c.find(" rho = ") == std::string::npos);
}

}  // namespace polyopt

namespace polyopt {
namespace {

TEST_CASE("opencl: each ghost through PREFIX_ghost_trace is its own system's kernel, ray for ray", "[opencl][pocl]") {
  OpenCLContext context;
  INFO("device: " << context.info().to_string());
  const Lens cooke = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/cooke_triplet.json");
  CompileOptions o;
  o.degree = 3;
  CompiledLens lens = compile_lens(cooke, o);
  lens.ghosts = compile_ghosts(cooke, o);
  REQUIRE(lens.ghosts.size() == 15);  // six interfaces in air: 6 * 5 / 2 two-reflection paths
  const bool dp = context.info().fp64;
  EmitOptions options;
  options.prefix = "lens";
  options.double_precision = dp;
  const std::string source = emit_opencl(lens, options);
  CHECK(source.find("#define LENS_GHOST_COUNT 15\n") != std::string::npos);
  // The table, read back through a kernel of our own.
  const std::string table_kernel =
      source +
      "__kernel void ghost_table(__global int* surfaces, __global LENS_REAL* intensity, __global int* known) {\n"
      "  const int g = (int)get_global_id(0) - 1;  /* from -1: one unknown ghost either side */\n"
      "  int s[2] = {-7, -7};\n  LENS_REAL t = -1;\n"
      "  known[g + 1] = lens_ghost_path(g, s, &t);\n"
      "  surfaces[2 * (g + 1)] = s[0];\n  surfaces[2 * (g + 1) + 1] = s[1];\n  intensity[g + 1] = t;\n}\n";
  const int rows = 17;
  Kernel table = context.kernel(table_kernel, "-Werror", "ghost_table");
  const std::size_t real_size = dp ? sizeof(double) : sizeof(float);
  DeviceBuffer surfaces = context.create_buffer(2 * rows * sizeof(int), CL_MEM_WRITE_ONLY);
  DeviceBuffer intensity = context.create_buffer(rows * real_size, CL_MEM_WRITE_ONLY);
  DeviceBuffer known = context.create_buffer(rows * sizeof(int), CL_MEM_WRITE_ONLY);
  table.set_args(surfaces, intensity, known);
  context.run(table, rows);
  const std::vector<int> s = context.read<int>(surfaces, 2 * rows), k = context.read<int>(known, rows);
  std::vector<double> t(rows);
  if (dp) {
    t = context.read<double>(intensity, rows);
  } else {
    const std::vector<float> f = context.read<float>(intensity, rows);
    t.assign(f.begin(), f.end());
  }
  CHECK(k.front() == 0);
  CHECK(k.back() == 0);
  for (std::size_t g = 0; g < lens.ghosts.size(); ++g) {
    INFO("ghost " << g);
    CHECK(k[g + 1] == 1);
    CHECK(s[2 * (g + 1)] == lens.ghosts[g].path.first);
    CHECK(s[2 * (g + 1) + 1] == lens.ghosts[g].path.second);
    CHECK(t[g + 1] == Approx(lens.ghosts[g].intensity).epsilon(dp ? 1e-15 : 1e-7));
  }

  // Rays over the first surface at up to 20 degrees: many pass each ghost, many are blocked.
  std::mt19937 rng(16);
  std::uniform_real_distribution<double> pos(-12, 12), dir(-0.34, 0.34);
  const int n = 4000;
  std::vector<double> rays(5 * n);
  for (int i = 0; i < n; ++i) {
    double* r = &rays[5 * i];
    r[0] = pos(rng), r[1] = pos(rng), r[2] = dir(rng), r[3] = dir(rng), r[4] = 550;
  }
  std::vector<float> rays_f(rays.begin(), rays.end());
  DeviceBuffer in = dp ? context.upload(rays) : context.upload(rays_f);
  DeviceBuffer out = context.create_buffer(6 * n * real_size, CL_MEM_WRITE_ONLY);
  auto read_out = [&]() {
    if (dp) return context.read<double>(out, 6 * n);
    const std::vector<float> f = context.read<float>(out, 6 * n);
    return std::vector<double>(f.begin(), f.end());
  };
  Kernel all = context.kernel(source, "-Werror", "lens_ghost_trace_rays");
  for (int g = -1; g <= static_cast<int>(lens.ghosts.size()); ++g) {
    INFO("ghost " << g);
    all.set_args(g, in, out, n);
    context.run(all, n);
    const std::vector<double> got = read_out();
    if (g < 0 || g == static_cast<int>(lens.ghosts.size())) {  // unknown: every ray blocked
      for (int i = 0; i < n; ++i) CHECK(got[6 * i + 5] == 0.0);
      continue;
    }
    // The ghost's system emitted on its own: the per-ghost kernel of the same system.
    EmitOptions alone = options;
    alone.prefix = "ghost";
    Kernel own = context.kernel(emit_opencl(lens.ghosts[g].system, alone), "-Werror", "ghost_trace_rays");
    own.set_args(in, out, n);
    context.run(own, n);
    const std::vector<double> expected = read_out();
    int passed = 0, differs_from_main = 0;
    for (int i = 0; i < n; ++i) {
      INFO("ray " << i);
      REQUIRE(got[6 * i + 5] == expected[6 * i + 5]);
      if (expected[6 * i + 5] == 0.0) continue;
      ++passed;
      for (int c = 0; c < 5; ++c) CHECK(got[6 * i + c] == expected[6 * i + c]);
      const TraceResult main = evaluate_compiled(lens, RayIn{rays[5 * i], rays[5 * i + 1], rays[5 * i + 2],
                                                              rays[5 * i + 3], rays[5 * i + 4]});
      differs_from_main += !main.valid() || std::abs(main.x - got[6 * i]) > 1e-3;
    }
    CHECK(passed > 20);  // some ghosts are mostly vignetted
    CHECK(differs_from_main > passed / 2);
  }
}

}  // namespace
}  // namespace polyopt
