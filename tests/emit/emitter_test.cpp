// The targets of the one emitter: the same entry points and the same generated code in every
// target's spelling, and each target's output compiled by its real compiler with warnings as
// errors, for every corpus lens (gcc and clang for C99, a C++ compiler for the header, nvcc for
// CUDA; a compiler that is not installed is skipped, saying so). Whether the code computes the
// right thing: the OpenCL kernel in opencl_emitter_test.cpp and validate, the C target in
// tests/device/c_target_test.cpp.
#include "emit/emitter.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "base/error.h"
#include "compile/prescription.h"

namespace polyopt {
namespace {

namespace fs = std::filesystem;

std::string lens_dir() { return std::string(POLYOPT_SOURCE_DIR) + "/lenses"; }

/// The corpus: every lenses/*.json except the regression limits.
std::vector<fs::path> corpus() {
  std::vector<fs::path> lenses;
  for (const auto& entry : fs::directory_iterator(lens_dir()))
    if (entry.path().extension() == ".json" && entry.path().filename() != "regression.json")
      lenses.push_back(entry.path());
  std::sort(lenses.begin(), lenses.end());
  return lenses;
}

/// A compiler by name on PATH, then the given fallbacks; "" when none is executable.
std::string find_tool(const std::string& name, const std::vector<std::string>& fallbacks = {}) {
  std::vector<std::string> candidates;
  if (const char* path = std::getenv("PATH")) {
    std::stringstream dirs(path);
    for (std::string dir; std::getline(dirs, dir, ':');)
      if (!dir.empty()) candidates.push_back(dir + "/" + name);
  }
  candidates.insert(candidates.end(), fallbacks.begin(), fallbacks.end());
  for (const std::string& c : candidates) {
    std::error_code ec;
    const auto status = fs::status(c, ec);
    if (!ec && fs::is_regular_file(status) && (status.permissions() & fs::perms::owner_exec) != fs::perms::none)
      return c;
  }
  return "";
}

struct Scratch {
  fs::path path;
  Scratch() {
    std::random_device seed;
    path = fs::temp_directory_path() / ("polyopt-emitter-test-" + std::to_string(seed()) + std::to_string(seed()));
    fs::create_directories(path);
  }
  ~Scratch() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
  void write(const std::string& name, const std::string& text) const { std::ofstream(path / name) << text; }
};

/// Runs `command` in `dir`; its exit status and output.
std::pair<int, std::string> run_in(const fs::path& dir, const std::string& command) {
  const fs::path log = dir / "command.log";
  const int rc = std::system(("cd '" + dir.string() + "' && " + command + " > '" + log.string() + "' 2>&1").c_str());
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  return {rc, text.str()};
}

/// The lenses the compile checks cover: the corpus at degree 3 (the code's shape, not its
/// accuracy, is what a compiler checks), a spectral and a reverse one, a fit, and one emitted in
/// double precision. Each gets the prefix of its file name, so that all fit in one file.
struct Emitted {
  std::string prefix;
  CompiledLens lens;
  EmitOptions options;
};
const std::vector<Emitted>& emitted_corpus() {
  static const std::vector<Emitted> all = [] {
    std::vector<Emitted> out;
    CompileOptions low;
    low.degree = 3;
    for (const fs::path& file : corpus()) {
      Emitted e{sanitize_identifier(file.stem().string()), compile_lens(load_lens(file.string()), low), {}};
      e.options.prefix = e.prefix;
      out.push_back(std::move(e));
    }
    const Lens gauss = load_lens(lens_dir() + "/double_gauss_50mm.json");
    CompileOptions spectral = low, reverse = low, fit;
    spectral.spectral = true;
    reverse.reverse = true;
    fit.fit = true;
    fit.degree = 5;
    fit.train_rays = 4000;
    out.push_back({"gauss_spectral", compile_lens(gauss, spectral), {}});
    out.push_back({"gauss_reverse", compile_lens(gauss, reverse), {}});
    out.push_back({"singlet_fit", compile_lens(load_lens(lens_dir() + "/singlet.json"), fit), {}});
    out.push_back({"anamorphic_double", compile_lens(load_lens(lens_dir() + "/anamorphic.json"), low), {}});
    out.back().options.double_precision = true;
    // A lens with its ghosts: PREFIX_ghost_trace, its table and its batch entry in every target.
    const Lens cooke = load_lens(lens_dir() + "/cooke_triplet.json");
    CompiledLens with_ghosts = compile_lens(cooke, low);
    with_ghosts.ghosts = compile_ghosts(cooke, low, 0, 4);
    out.push_back({"cooke_ghosts", std::move(with_ghosts), {}});
    for (Emitted& e : out) e.options.prefix = e.prefix;
    return out;
  }();
  return all;
}

std::string text_of(const CompiledLens& lens, Target target, const EmitOptions& options, const std::string& ext) {
  for (const EmittedFile& f : emit_target(lens, target, options))
    if (f.extension == ext) return f.text;
  FAIL("no " << ext << " file");
  return "";
}

/// From the ray test to the end of P_trace: the part every target must share word for word.
std::string trace_body(const std::string& source) {
  const std::size_t start = source.find("  int pass = ");
  const std::size_t end = source.find("  return 1;\n}\n", start);
  REQUIRE(start != std::string::npos);
  REQUIRE(end != std::string::npos);
  return source.substr(start, end - start);
}

}  // namespace

TEST_CASE("targets: one plan, the same entry points and the same code in every spelling", "[targets]") {
  CompileOptions o;
  o.degree = 5;
  for (const char* name : {"double_gauss_50mm.json", "anamorphic.json"}) {
    INFO(name);
    const CompiledLens lens = compile_lens(load_lens(lens_dir() + "/" + name), o);
    EmitOptions eo;
    eo.prefix = "lens";
    const std::string cl = text_of(lens, Target::opencl, eo, ".cl");
    const std::string cuh = text_of(lens, Target::cuda, eo, ".cuh");
    const std::string h = text_of(lens, Target::c, eo, ".h"), c = text_of(lens, Target::c, eo, ".c");
    const std::string trace = "int lens_trace(const LENS_REAL in[5], LENS_REAL out[4], LENS_REAL* transmittance)";
    CHECK(cl.find("static inline " + trace + " {") != std::string::npos);
    CHECK(cuh.find("__host__ __device__ __forceinline__ " + trace + " {") != std::string::npos);
    CHECK(h.find(trace + ";") != std::string::npos);
    CHECK(c.find("\n" + trace + " {") != std::string::npos);
    CHECK(cl.find("__kernel void lens_trace_rays(__global const LENS_REAL* rays_in, __global LENS_REAL* rays_out, int "
                  "n_rays) {") != std::string::npos);
    // The lanes kernels, OpenCL only: the same body on vector types.
    CHECK(cl.find("__kernel void lens_trace_soa(__global const LENS_REAL* rays_in, __global LENS_REAL* rays_out, int "
                  "n_rays) {") != std::string::npos);
    CHECK(cl.find("__kernel void lens_trace_rays_lanes(__global const LENS_REAL* rays_in, __global LENS_REAL* "
                  "rays_out, int n_rays) {") != std::string::npos);
    CHECK(cl.find("static inline LENS_REALV lens_trace_lanes(const LENS_REALV in[5], LENS_REALV out[4], LENS_REALV* "
                  "transmittance) {") != std::string::npos);
    CHECK(cuh.find("_lanes") == std::string::npos);
    CHECK(c.find("_lanes") == std::string::npos);
    CHECK(cuh.find(
              "static __global__ void lens_trace_rays(const LENS_REAL* __restrict__ rays_in, LENS_REAL* __restrict__ "
              "rays_out, int n_rays) {") != std::string::npos);
    CHECK(h.find("void lens_trace_rays(const LENS_REAL* LENS_RESTRICT rays_in, LENS_REAL* LENS_RESTRICT rays_out, int "
                 "n_rays);") != std::string::npos);
    CHECK(h.find("extern \"C\" {") != std::string::npos);
    CHECK(c.find("#include \"lens.h\"") != std::string::npos);
    // The device function is one text in every target: the spellings differ only around it.
    CHECK(trace_body(cuh) == trace_body(cl));
    CHECK(trace_body(c) == trace_body(cl));
    // Each file says what it is, and documents its entry points and precision at the top.
    for (const std::string* s : {&cl, &cuh, &h, &c}) {
      CHECK(s->find("// Entry points:") < s->find("\n#"));
      CHECK(s->find("LENS_REAL is float unless defined before this") < s->find("\n#"));
    }
    CHECK(cuh.find("(CUDA C++)") != std::string::npos);
    CHECK(c.find("(C99)") != std::string::npos);
    // No dynamic allocation or host-only calls in the CUDA header.
    for (const char* banned : {"malloc", "free(", " new ", "printf", "std::"})
      CHECK(cuh.find(banned) == std::string::npos);
  }
}

TEST_CASE("targets: --target names", "[targets]") {
  CHECK(parse_targets("opencl", "--target") == std::vector<Target>{Target::opencl});
  CHECK(parse_targets("c,cuda", "--target") == std::vector<Target>{Target::cuda, Target::c});
  CHECK(parse_targets("all", "--target") == std::vector<Target>{Target::opencl, Target::cuda, Target::c});
  CHECK(parse_targets("c,c", "--target") == std::vector<Target>{Target::c});
  try {
    parse_targets("opencl,cdua", "--target");
    FAIL("accepted cdua");
  } catch (const Error& e) {
    CHECK(std::string(e.what()) ==
          "--target: unknown target 'cdua': use opencl, cuda, c or all (did you mean 'cuda'?)");
  }
  CHECK_THROWS_AS(parse_targets("", "--target"), Error);
}

TEST_CASE("targets: the C output of every corpus lens compiles as strict C99 with gcc and clang, and its header as C++",
          "[targets][cc]") {
  const Scratch dir;
  std::string sources, includes;
  for (const Emitted& e : emitted_corpus()) {
    EmitOptions o = e.options;
    o.c_header_name = e.prefix + ".h";
    const std::vector<EmittedFile> files = emit_target(e.lens, Target::c, o);
    dir.write(e.prefix + ".h", files[0].text);
    dir.write(e.prefix + ".c", files[1].text);
    sources += " " + e.prefix + ".c";
    includes += "#include \"" + e.prefix + ".h\"\n";
  }
  dir.write("all.cpp", includes + "int main() { return 0; }\n");
  bool any = false;
  for (const char* compiler : {"gcc", "clang"}) {
    const std::string cc = find_tool(compiler);
    if (cc.empty()) {
      WARN(compiler << " not found: its strict C99 check is skipped");
      continue;
    }
    any = true;
    // -Wdouble-promotion: a float target computes in float throughout.
    const auto [rc, output] =
        run_in(dir.path, cc + " -std=c99 -Wall -Wextra -Werror -pedantic -Wdouble-promotion -O2 -c" + sources);
    INFO(compiler << ":\n" << output);
    CHECK(rc == 0);
  }
  for (const char* compiler : {"g++", "clang++"}) {
    const std::string cxx = find_tool(compiler);
    if (cxx.empty()) continue;
    const auto [rc, output] =
        run_in(dir.path, cxx + " -std=c++17 -Wall -Wextra -Werror -pedantic -fsyntax-only all.cpp");
    INFO(compiler << ":\n" << output);
    CHECK(rc == 0);
  }
  CHECK(any);
}

TEST_CASE("targets: the CUDA output of every corpus lens compiles with nvcc, warnings as errors", "[targets][nvcc]") {
  std::string nvcc;
  if (const char* env = std::getenv("POLYOPT_NVCC")) nvcc = env;
  if (nvcc.empty()) nvcc = find_tool("nvcc", {"/usr/local/cuda/bin/nvcc"});
  if (nvcc.empty()) {
    WARN("nvcc not found (PATH, /usr/local/cuda/bin, $POLYOPT_NVCC): the CUDA compile check is skipped");
    return;
  }
  const Scratch dir;
  // One translation unit with every header: each kernel launched from the host, each device
  // function called from a kernel of the user's and from host code, as a renderer would.
  std::string cu = "#include <cuda_runtime.h>\n";
  for (const Emitted& e : emitted_corpus()) {
    const std::string P = [&] {
      std::string s = e.prefix;
      for (char& ch : s) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      return s;
    }();
    dir.write(e.prefix + ".cuh", text_of(e.lens, Target::cuda, e.options, ".cuh"));
    const std::string R = P + "_REAL", p = e.prefix;
    cu += "#include \"" + p + ".cuh\"\n";
    cu += "__global__ void " + p + "_user_kernel(const " + R + "* in, " + R +
          "* out, int* valid) {\n"
          "  " +
          R + " t;\n  *valid = " + p + "_trace(in, out, &t);\n}\n";
    cu += "int " + p + "_launch(const " + R + "* in, " + R +
          "* out, int n) {\n"
          "  " +
          p +
          "_trace_rays<<<(n + 255) / 256, 256>>>(in, out, n);\n"
          "  " +
          R +
          " host_in[5] = {0, 0, 0, 0, 550}, host_out[4], t;\n"
          "  return " +
          p + "_trace(host_in, host_out, &t) + (int)cudaGetLastError();\n}\n";
  }
  dir.write("all.cu", cu);
  const auto [rc, output] = run_in(dir.path, "'" + nvcc + "' -std=c++17 -Werror all-warnings -c all.cu -o all.o");
  INFO(nvcc << ":\n" << output);
  CHECK(rc == 0);
}

}  // namespace polyopt
