// The emitted sample_aperture against the library's: the same rays, weights and
// statuses on PoCL, in double and in float, wide open and stopped down at run
// time.
#include <catch2/catch.hpp>

#include <cmath>
#include <regex>
#include <utility>
#include <vector>

#include "compile/compiler.h"
#include "compile/prescription.h"
#include "compile/sampling.h"
#include "device/opencl_host.h"
#include "emit/opencl_emitter.h"
#include "emit/sampling_emitter.h"

using namespace polyopt;

namespace {
Lens lens_file(const std::string& name) { return load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name); }

/// Runs a sampling kernel of the PREFIX_sample_rays signature (points: 5 reals each, out: 7) over
/// `items` work items, in double or in float, and returns its output as doubles.
std::vector<double> run_sample_kernel(OpenCLContext& context, Kernel& kernel, const std::vector<double>& points,
                                      std::size_t items, double stop_scale, bool double_precision) {
  const int n = static_cast<int>(points.size() / 5);
  auto run = [&](auto zero) {
    using Real = decltype(zero);
    const std::vector<Real> converted(points.begin(), points.end());
    DeviceBuffer in = context.upload(converted);
    DeviceBuffer out = context.create_output_buffer(7 * points.size() / 5 * sizeof(Real));
    kernel.set_args(in, out, n, static_cast<Real>(stop_scale));
    context.run(kernel, items);
    const std::vector<Real> r = context.read<Real>(out, 7 * points.size() / 5);
    return std::vector<double>(r.begin(), r.end());
  };
  return double_precision ? run(double(0)) : run(float(0));
}
}  // namespace

TEST_CASE(
    "sampling emitter: the entry points are there, with only the emitted "
    "file's macros",
    "[opencl]") {
  CompileOptions o;
  o.degree = 5;
  const CompiledLens c = compile_lens(lens_file("double_gauss_50mm.json"), o);
  const std::string source = emit_opencl(c);
  const std::string p = sanitize_identifier(c.name), P = [&] {
    std::string s = p;
    for (char& ch : s) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    return s;
  }();
  CHECK(source.find("int " + p + "_sample_aperture(const " + P + "_REAL sensor[2], const " + P + "_REAL stop[2], " + P +
                    "_REAL lambda_nm, " + P + "_REAL ray[4], " + P + "_REAL* weight)") != std::string::npos);
  CHECK(source.find("__kernel void " + p + "_sample_rays(") != std::string::npos);
  // No bare floating literal in the sampling code, and no hard-coded real type.
  const std::string sampling = emit_sampling_opencl(c, p, P);
  std::string code = std::regex_replace(sampling, std::regex("//[^\n]*"), "");
  code = std::regex_replace(code, std::regex(P + "_LITERAL\\([-+0-9.e]+\\)"), "L");
  CHECK_FALSE(std::regex_search(code, std::regex("[0-9]\\.[0-9]|[0-9]e[-+]?[0-9]|\\.[0-9]")));
  code = std::regex_replace(code, std::regex(p + "|" + P),
                            "LENS");  // the lens's name says "double"
  CHECK(code.find("double") == std::string::npos);
  CHECK(code.find("float") == std::string::npos);
  // A lens without a stop among its apertures gets no sampler, and says so.
  CompiledLens no_stop = c;
  no_stop.apertures.clear();
  CHECK(emit_sampling_opencl(no_stop, p, P).find("No aperture stop") != std::string::npos);
}

TEST_CASE("sampling emitter: the kernel agrees with ApertureSampler on PoCL", "[opencl][pocl]") {
  OpenCLContext context;
  INFO("device: " << context.info().to_string());
  const Lens lens = lens_file("double_gauss_50mm.json");
  // Taylor forward and reverse, and a forward fit with its pupil variable stretched toward the
  // rim (the solver's ray back from the fit's variables unstretches it).
  for (auto [reverse, stretched] : {std::pair{false, false}, {true, false}, {false, true}}) {
    CompileOptions o;
    o.degree = 5;
    o.reverse = reverse;
    o.fit = stretched;
    o.fit_rim_stretch = stretched ? 0.4 : 0;
    o.train_rays = 6000;
    const CompiledLens c = compile_lens(lens, o);
    REQUIRE(c.input.stretched() == stretched);
    const ApertureSampler cpu(c);
    // Points over the field (to 90 % of the half-diagonal) and the stop disc.
    std::vector<double> points;
    for (double fx : {0.0, 0.5, 0.9})
      for (double fy : {0.0, -0.6, 0.9})
        for (int i = 0; i < 9; ++i)
          for (int j = 0; j < 9; ++j) {
            const double u = -1 + (i + 0.5) / 4.5, v = -1 + (j + 0.5) / 4.5;
            if (u * u + v * v > 1) continue;
            points.insert(points.end(), {fx * 18, fy * 12, u, v, c.wavelength_nm});
          }
    const int n = static_cast<int>(points.size() / 5);
    // Newton on the rotationally symmetric form (the default) and on the ray's polynomials.
    for (auto [dp, symmetric] : {std::pair{true, true}, {false, true}, {true, false}}) {
      if (dp && !context.info().fp64) continue;
      REQUIRE(c.symmetric.has_value());
      EmitOptions e;
      e.double_precision = dp;
      e.use_symmetry = symmetric;
      const std::string source = emit_opencl(c, e);
      CHECK((source.find("_sample_pair(") != std::string::npos) == symmetric);
      Kernel kernel = context.kernel(source, "-Werror", sanitize_identifier(c.name) + "_sample_rays");
      for (double scale : {1.0, 0.5}) {
        INFO("reverse " << reverse << ", stretched fit " << stretched << ", double " << dp << ", symmetric form "
                        << symmetric << ", stop scale " << scale);
        const std::vector<double> result = run_sample_kernel(context, kernel, points, n, scale, dp);
        int agree = 0, valid = 0;
        for (int i = 0; i < n; ++i) {
          const double* pt = &points[5 * i];
          const ApertureSample s = cpu.sample(pt, pt + 2, pt[4], scale);
          const double* got = &result[7 * i];
          const bool got_valid = got[5] == 0;
          INFO("point " << pt[0] << " " << pt[1] << " " << pt[2] << " " << pt[3] << ": cpu "
                        << describe(s.status, s.surface) << " w " << s.weight << ", device status " << got[5] << " w "
                        << got[4]);
          agree += got_valid == s.valid;
          if (!(got_valid && s.valid)) continue;
          ++valid;
          const double tol = dp ? 1e-9 : 2e-3;
          for (int k = 0; k < 4; ++k) CHECK(std::abs(got[k] - s.ray[k]) < tol * (1 + std::abs(s.ray[k])));
          CHECK(std::abs(got[4] / s.weight - 1) < (dp ? 1e-7 : 2e-2));
          CHECK(got[6] <= 30);
        }
        CHECK(valid > n / 2);
        // Float may decide a ray that grazes a rim the other way, rarely.
        CHECK(agree >= (dp ? n : n - 3));
      }
    }
  }
}

TEST_CASE("sampling emitter: the lanes form takes each lane through the scalar solver's steps", "[opencl][pocl]") {
  // lens_sample_aperture_lanes on 16 points at once against lens_sample_rays one point per work
  // item: the same status, iterations, ray and weight in every lane, for a symmetric lens (and
  // spectral), a fit in the pupil and angle variables, and a lens of cylinders (general form);
  // with points outside the stop (status 3), blocked ones, and a last, partial group.
  OpenCLContext context;
  const std::string test_kernel = R"(
__kernel void lanes_sample(__global const LENS_REAL* points, __global LENS_REAL* out, int n, LENS_REAL stop_scale) {
  const int first = (int)get_global_id(0) * LENS_LANES;
  LENS_REAL a[5][LENS_LANES];
  for (int j = 0; j < LENS_LANES; ++j)
    for (int k = 0; k < 5; ++k) a[k][j] = points[5 * (first + j < n ? first + j : n - 1) + k];
  const LENS_REALV sensor[2] = {LENS_CAT(vload, LENS_LANES)(0, a[0]), LENS_CAT(vload, LENS_LANES)(0, a[1])};
  const LENS_REALV stop[2] = {LENS_CAT(vload, LENS_LANES)(0, a[2]), LENS_CAT(vload, LENS_LANES)(0, a[3])};
  LENS_REALV ray[4], weight, iterations;
  const LENS_REALV status = lens_sample_aperture_lanes(sensor, stop, LENS_CAT(vload, LENS_LANES)(0, a[4]), stop_scale,
                                                       ray, &weight, &iterations);
  LENS_REAL r[7][LENS_LANES];
  for (int k = 0; k < 4; ++k) LENS_CAT(vstore, LENS_LANES)(ray[k], 0, r[k]);
  LENS_CAT(vstore, LENS_LANES)(weight, 0, r[4]);
  LENS_CAT(vstore, LENS_LANES)(status, 0, r[5]);
  LENS_CAT(vstore, LENS_LANES)(iterations, 0, r[6]);
  for (int j = 0; j < LENS_LANES && first + j < n; ++j)
    for (int k = 0; k < 7; ++k) out[7 * (first + j) + k] = r[k][j];
}
)";
  struct Case {
    const char* lens;
    bool fit, spectral;
    int degree;
    double rim_stretch;
  };
  for (const Case& k :
       {Case{"double_gauss_50mm.json", false, false, 5, 0}, Case{"double_gauss_50mm.json", false, true, 5, 0},
        Case{"wide_angle_28mm.json", true, false, 7, 0}, Case{"wide_angle_28mm.json", true, false, 7, 0.4},
        Case{"anamorphic.json", false, false, 5, 0}}) {
    const Lens lens = lens_file(k.lens);
    CompileOptions o;
    o.degree = k.degree;
    o.fit = k.fit;
    o.spectral = k.spectral;
    o.fit_rim_stretch = k.rim_stretch;
    const CompiledLens c = compile_lens(lens, o);
    REQUIRE(c.input.pupil_angle == k.fit);
    REQUIRE(c.input.stretched() == (k.rim_stretch > 0));
    // Points over the sensor (to its corners and a little past them) and the stop disc, a few
    // outside it; and one more where that is a multiple of 16, so that the last group is partial.
    std::vector<double> points;
    for (double fx : {0.0, 0.3, 0.7, 1.05})
      for (double fy : {0.0, -0.5, 0.8, 1.05})
        for (int i = 0; i < 9; ++i)
          for (int j = 0; j < 9; ++j) {
            const double u = -1.1 + 2.2 * i / 8, v = -1.1 + 2.2 * j / 8;
            if (u * u + v * v > 1.4) continue;
            const double lambda = k.spectral ? 450 + 25 * ((i + j) % 10) : c.wavelength_nm;
            points.insert(points.end(), {fx * lens.sensor_width_mm / 2, fy * lens.sensor_height_mm / 2, u, v, lambda});
          }
    if (points.size() / 5 % 16 == 0) points.insert(points.end(), {1.0, -2.0, 0.2, 0.3, c.wavelength_nm});
    const int n = static_cast<int>(points.size() / 5);
    REQUIRE(n % 16 != 0);
    for (bool dp : {true, false}) {
      if (dp && !context.info().fp64) continue;
      EmitOptions e;
      e.prefix = "lens";
      e.double_precision = dp;
      const std::string source = emit_opencl(c, e) + test_kernel;
      Kernel scalar = context.kernel(source, "-Werror", "lens_sample_rays");
      Kernel lanes = context.kernel(source, "-Werror", "lanes_sample");
      for (double scale : {1.0, 0.5}) {
        INFO(k.lens << (k.fit ? " fit" : "") << (k.spectral ? " spectral" : "") << ", double " << dp
                    << ", stop scale " << scale);
        const std::vector<double> one = run_sample_kernel(context, scalar, points, n, scale, dp),
                                  many = run_sample_kernel(context, lanes, points, (n + 15) / 16, scale, dp);
        int valid = 0, blocked_or_bad = 0, mismatched = 0;
        for (int i = 0; i < n; ++i) {
          const double *a = &one[7 * i], *b = &many[7 * i];
          bool same = a[5] == b[5] && a[6] == b[6];
          if (a[5] == 0) {
            ++valid;
            for (int r = 0; r < 5; ++r) same = same && std::abs(a[r] - b[r]) <= (dp ? 1e-12 : 1e-5) * (1 + std::abs(a[r]));
          } else {
            ++blocked_or_bad;
            same = same && b[4] == 0 && std::isnan(b[0]);
          }
          if (!same) {
            ++mismatched;
            UNSCOPED_INFO("point " << i << ": scalar status " << a[5] << " steps " << a[6] << " ray " << a[0] << " "
                                   << a[1] << " w " << a[4] << "; lanes status " << b[5] << " steps " << b[6] << " ray "
                                   << b[0] << " " << b[1] << " w " << b[4]);
          }
        }
        CHECK(mismatched == 0);
        CHECK(valid > n / 3);
        CHECK(blocked_or_bad > n / 20);
      }
    }
  }
}

namespace {
/// The body of the emitted function `name`, without comments.
std::string function_body(const std::string& source, const std::string& name) {
  const std::size_t start = source.find(name + "(const");
  const std::size_t end = source.find("\n}\n", start);
  std::string body = source.substr(start, end - start);
  return std::regex_replace(body, std::regex("//[^\n]*"), "");
}
std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}
}  // namespace

TEST_CASE("sampling emitter: the operation count matches the emitted Newton system", "[sampling]") {
  // Every binary multiply, add and subtract of the system functions is spelled with spaces
  // around it, so counting them counts their flops; the chain rule of _sample_pair (a loop in
  // the text) is counted per position: 18 multiply-adds and 30 other flops.
  const Lens lens = lens_file("double_gauss_50mm.json");
  for (bool spectral : {false, true}) {
    CompileOptions o;
    o.degree = 7;
    o.spectral = spectral;
    const CompiledLens c = compile_lens(lens, o);
    double flops[2] = {0, 0};
    for (bool symmetric : {true, false}) {
      INFO("spectral " << spectral << ", symmetric form " << symmetric);
      EmitOptions e;
      e.prefix = "lens";
      e.use_symmetry = symmetric;
      const std::string source = emit_opencl(c, e);
      const SamplingOperations ops = count_sampling_operations(c, symmetric);
      int index = 0;
      for (const char* name : {"lens_sample_system", "lens_sample_direction"}) {
        const PlanOperations& counted = index++ == 0 ? ops.newton : ops.direction;
        const std::string body = function_body(source, name);
        const double positions = symmetric ? (std::string(name) == "lens_sample_system" ? 2 : 1) : 0;
        const double text =
            static_cast<double>(occurrences(body, " * ") + occurrences(body, " + ") + occurrences(body, " - "));
        CHECK(2 * counted.fma + counted.other == text + positions * (2 * 18 + 30));
        CHECK(counted.sqrt_div == 0);
      }
      flops[symmetric ? 0 : 1] = ops.newton.flops();
    }
    // The symmetric form's Newton system is several times cheaper than the ray's polynomials.
    CHECK(4 * flops[0] < flops[1]);
  }
  // A reverse compile has no direction Jacobian to evaluate.
  CompileOptions o;
  o.degree = 5;
  o.reverse = true;
  CHECK(count_sampling_operations(compile_lens(lens, o)).direction.flops() == 0);
}
