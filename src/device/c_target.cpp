#include "device/c_target.h"

#include <dlfcn.h>
#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <random>

#include "base/atomic_file.h"
#include "base/error.h"
#include "emit/emitter.h"

namespace polyopt {
namespace {

/// A fresh directory under the system's temporary directory, removed with everything in it.
struct ScratchDirectory {
  std::filesystem::path path;
  ScratchDirectory() {
    std::random_device seed;
    const auto base = std::filesystem::temp_directory_path();
    for (int attempt = 0; attempt < 100; ++attempt) {
      path = base / fmt::format("polyopt-c-target-{:016x}", (std::uint64_t(seed()) << 32) ^ seed());
      if (std::filesystem::create_directory(path)) return;
    }
    throw Error(base.string(), "cannot create a temporary directory for the C target");
  }
  ~ScratchDirectory() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
};

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

CTargetLibrary::CTargetLibrary(const CompiledLens& lens, const CTargetOptions& options)
    : double_precision_(options.double_precision) {
  EmitOptions eo;
  eo.prefix = "polyopt_lens";  // one name whatever the lens, for dlsym
  eo.double_precision = options.double_precision;
  eo.c_header_name = "lens.h";
  const std::vector<EmittedFile> files = emit_target(lens, Target::c, eo);
  const ScratchDirectory dir;
  write_file_atomically((dir.path / "lens.h").string(), files[0].text);
  write_file_atomically((dir.path / "lens.c").string(), files[1].text);
  const char* cc_env = std::getenv("CC");
  const std::string cc = !options.compiler.empty() ? options.compiler : cc_env && *cc_env ? cc_env : "cc";
  const std::string library = (dir.path / "lens.so").string(), log = (dir.path / "cc.log").string();
  const std::string command = fmt::format("{} -std=c99 -shared -fPIC {} -o {} {} -lm", cc, options.flags,
                                          quoted(library), quoted((dir.path / "lens.c").string()));
  if (std::system((command + " > " + quoted(log) + " 2>&1").c_str()) != 0) {
    std::string output;
    try {
      output = read_file(log);
    } catch (const Error&) {
    }
    throw Error("C target", fmt::format("'{}' failed:\n{}", command, output));
  }
  handle_ = dlopen(library.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle_) throw Error(library, fmt::format("cannot load the compiled C target: {}", dlerror()));
  trace_rays_ = reinterpret_cast<void (*)(const void*, void*, int)>(dlsym(handle_, "polyopt_lens_trace_rays"));
  if (!trace_rays_) {
    dlclose(handle_);
    throw Error(library, "the compiled C target has no polyopt_lens_trace_rays");
  }
  sample_rays_ = dlsym(handle_, "polyopt_lens_sample_rays");  // absent without a stop
}

CTargetLibrary::~CTargetLibrary() {
  if (handle_) dlclose(handle_);
}

void CTargetLibrary::sample_rays_raw(const void* points, void* out, int n_points, double stop_scale) const {
  if (!sample_rays_) throw Error("C target", "the lens has no aperture stop, so no polyopt_lens_sample_rays");
  if (double_precision_)
    reinterpret_cast<void (*)(const double*, double*, int, double)>(sample_rays_)(
        static_cast<const double*>(points), static_cast<double*>(out), n_points, stop_scale);
  else
    reinterpret_cast<void (*)(const float*, float*, int, float)>(sample_rays_)(
        static_cast<const float*>(points), static_cast<float*>(out), n_points, static_cast<float>(stop_scale));
}

void CTargetLibrary::trace_rays_raw(const void* rays_in, void* rays_out, int n_rays) const {
  trace_rays_(rays_in, rays_out, n_rays);
}

namespace {

template <class Real>
std::vector<TraceResult> trace_as(const CTargetLibrary& library, const std::vector<RayIn>& rays) {
  std::vector<Real> in(5 * rays.size()), out(6 * rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const RayIn& r = rays[i];
    const double v[5] = {r.x, r.y, r.dx, r.dy, r.lambda_nm};
    for (int k = 0; k < 5; ++k) in[5 * i + k] = static_cast<Real>(v[k]);
  }
  library.trace_rays_raw(in.data(), out.data(), static_cast<int>(rays.size()));
  std::vector<TraceResult> results(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Real* o = &out[6 * i];
    TraceResult& t = results[i];
    if (o[5] != 1) {
      t.reason = BlockReason::miss;
      continue;
    }
    t.x = o[0];
    t.y = o[1];
    t.dx = o[2];
    t.dy = o[3];
    t.transmittance = o[4];
  }
  return results;
}

}  // namespace

std::vector<TraceResult> CTargetLibrary::trace(const std::vector<RayIn>& rays) const {
  if (rays.size() > 0x7fffffff)
    throw Error("C target", fmt::format("{} rays in one call, at most 2^31 - 1", rays.size()));
  return double_precision_ ? trace_as<double>(*this, rays) : trace_as<float>(*this, rays);
}

}  // namespace polyopt
