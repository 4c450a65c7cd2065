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
  for (bool reverse : {false, true}) {
    CompileOptions o;
    o.degree = 5;
    o.reverse = reverse;
    const CompiledLens c = compile_lens(lens, o);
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
        INFO("reverse " << reverse << ", double " << dp << ", symmetric form " << symmetric << ", stop scale "
                        << scale);
        std::vector<double> result(7 * n);
        if (dp) {
          DeviceBuffer in = context.upload(points);
          DeviceBuffer out = context.create_buffer(7 * n * sizeof(double), CL_MEM_WRITE_ONLY);
          kernel.set_args(in, out, n, scale);
          context.run(kernel, n);
          result = context.read<double>(out, 7 * n);
        } else {
          const std::vector<float> pf(points.begin(), points.end());
          DeviceBuffer in = context.upload(pf);
          DeviceBuffer out = context.create_buffer(7 * n * sizeof(float), CL_MEM_WRITE_ONLY);
          kernel.set_args(in, out, n, static_cast<float>(scale));
          context.run(kernel, n);
          const std::vector<float> f = context.read<float>(out, 7 * n);
          result.assign(f.begin(), f.end());
        }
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
