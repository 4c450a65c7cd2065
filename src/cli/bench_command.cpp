// polyopt bench: compile time and ray throughput.
#include <fmt/format.h>

#include <sys/resource.h>
#include <time.h>
#include <algorithm>
#include <chrono>
#include <iostream>

#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/compiler.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "compile/ray_set.h"
#include "emit/spelling.h"
#include "device/c_target.h"
#include "device/exact_device.h"
#include "device/opencl_host.h"
#include "device/validate.h"

namespace polyopt::cli {
namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

/// CPU time of this thread (ms): the CPU figures count the time the thread ran, so another
/// process on the machine does not inflate them.
double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

struct BenchCommand final : Command {
  std::string lens_path, device;
  CompileFlags flags;
  int rays = 1000000, repeat = 5, max_degree = 11;
  bool as_json = false;
  std::string targets = "opencl";
  void setup(CLI::App* app) override {
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    flags.add(app);
    app->add_option("--rays", rays, "Rays per throughput run (default 1000000)")->check(CLI::Range(1, 100000000));
    app->add_option("--repeat", repeat, "Repetitions; the median is reported (default 5)")->check(CLI::Range(1, 1000));
    app->add_option("--max-degree", max_degree, "Highest degree of the compile-time table (default 11)")
        ->check(CLI::Range(3, kMaxDegree));
    app->add_option("--device", device, "OpenCL device: P:D, or part of its name (default: PoCL's CPU)");
    app->add_option("--target", targets,
                    "What runs the polynomials besides the CPU evaluator: opencl (the kernel on --device), c (the "
                    "C target compiled by the system cc, one thread), both as opencl,c, or all (default opencl)");
    app->add_flag("--json", as_json, "Print JSON");
  }
  int run() override {
    using clock = std::chrono::steady_clock;
    const std::vector<Target> chosen = parse_targets(targets, "--target");
    const bool on_opencl = std::count(chosen.begin(), chosen.end(), Target::opencl) > 0;
    const bool on_c = std::count(chosen.begin(), chosen.end(), Target::c) > 0;
    const Lens lens = load_lens(lens_path);
    json j{{"lens", lens.name}, {"variables", flags.spectral ? 5 : 4}};
    // Compile time per degree: the median of `repeat` compiles.
    json compile_table = json::array();
    // A fit takes seconds, not milliseconds: it is timed at the chosen degree only.
    const int first_degree = flags.fit ? flags.degree : 3, last_degree = flags.fit ? flags.degree : max_degree;
    double fit_ms = NAN;
    for (int d = first_degree; d <= last_degree; ++d) {
      CompileOptions o = flags.options();
      o.degree = d;
      std::vector<double> ms, fit;
      std::size_t terms = 0;
      for (int r = 0; r < repeat; ++r) {
        const auto t0 = clock::now();
        const CompiledLens c = compile_lens(lens, o);
        ms.push_back(std::chrono::duration<double, std::milli>(clock::now() - t0).count());
        if (c.domain.fitted) fit.push_back(1000 * c.fit.seconds);
        terms = c.modulation.num_terms();
        for (const auto& p : c.main) terms += p.num_terms();
      }
      json row{{"degree", d}, {"compile_ms", median(ms)}, {"terms", terms}, {"peak_rss_mb", peak_rss_mb()}};
      if (!fit.empty()) row["fit_ms"] = fit_ms = median(fit);
      compile_table.push_back(row);
    }
    j["method"] = flags.fit ? "fit" : "taylor";
    j["compile"] = compile_table;
    if (flags.fit) j["fit_ms"] = fit_ms;

    // Throughput at the chosen degree, on the same rays: the standard set, tiled.
    const CompiledLens c = compile_lens(lens, flags.options());
    const RaySet set = standard_rays(lens, ray_set_options_for(c, 4000));
    if (set.rays.empty()) throw Error(lens_path, "no ray of the standard set passes the stop");
    std::vector<RayIn> batch(static_cast<std::size_t>(rays));
    for (std::size_t i = 0; i < batch.size(); ++i) batch[i] = set.rays[i % set.rays.size()];
    const ExactReference reference = exact_reference(lens, c);
    const TraceOptions& to = reference.options;

    j["degree"] = c.degree;
    j["rays"] = batch.size();
    json exact, exact_float, poly;
    if (on_opencl) {
      OpenCLContext context(device);
      auto device_rate = [&](auto&& run_once) {
        DeviceTimings first;
        run_once(&first);  // warm-up, includes the build
        std::vector<double> kernel_ms, transfer_ms;
        for (int r = 0; r < repeat; ++r) {
          DeviceTimings t;
          run_once(&t);
          kernel_ms.push_back(t.kernel_ms);
          transfer_ms.push_back(t.upload_ms + t.download_ms);
        }
        const double k = median(kernel_ms);
        return json{{"rays_per_second", batch.size() / (k / 1000.0)},
                    {"kernel_ms", k},
                    {"transfer_ms", median(transfer_ms)},
                    {"build_ms", first.build_ms}};
      };
      exact = device_rate([&](DeviceTimings* t) { trace_exact_device(context, reference.lens, batch, to, false, t); });
      exact_float =
          device_rate([&](DeviceTimings* t) { trace_exact_device(context, reference.lens, batch, to, true, t); });
      poly = device_rate([&](DeviceTimings* t) { trace_polynomial_device(context, c, batch, false, t); });
      j["device"] = context.info().to_string();
      j["exact_kernel_double"] = exact;
      j["exact_kernel_float"] = exact_float;
      j["polynomial_kernel_float"] = poly;
      j["speedup_vs_exact_double"] = poly["rays_per_second"].get<double>() / exact["rays_per_second"].get<double>();
      j["speedup_vs_exact_float"] =
          poly["rays_per_second"].get<double>() / exact_float["rays_per_second"].get<double>();
    }

    // The library's CPU evaluation, one thread.
    const BatchEvaluator evaluator(c);
    std::vector<TraceResult> out(batch.size());
    evaluator.evaluate(batch.data(), std::min<std::size_t>(batch.size(), 10000), out.data());
    std::vector<double> cpu_ms;
    for (int r = 0; r < repeat; ++r) {
      const double t0 = thread_cpu_ms();
      evaluator.evaluate(batch.data(), batch.size(), out.data());
      cpu_ms.push_back(thread_cpu_ms() - t0);
    }
    const double cpu = median(cpu_ms);
    const std::size_t exact_cpu_rays = std::min<std::size_t>(batch.size(), 200000);
    const double t0 = thread_cpu_ms();
    for (std::size_t i = 0; i < exact_cpu_rays; ++i) out[i] = trace_exact(reference.lens, batch[i], to);
    const double exact_cpu = thread_cpu_ms() - t0;
    j["cpu_evaluate"] = {{"rays_per_second", batch.size() / (cpu / 1000.0)},
                         {"ms", cpu},
                         {"threads", 1},
                         {"monomials", evaluator.num_monomials()}};
    j["cpu_exact_tracer"] = {{"rays_per_second", exact_cpu_rays / (exact_cpu / 1000.0)}, {"threads", 1}};
    if (on_c) {
      // The generated C99, float as a renderer would build it: -O3 -march=native by the system cc.
      const CTargetOptions c_options;
      const auto t_build = clock::now();
      const CTargetLibrary library(c, c_options);
      const double build_ms = std::chrono::duration<double, std::milli>(clock::now() - t_build).count();
      std::vector<float> in(5 * batch.size()), rays_out(6 * batch.size());
      for (std::size_t i = 0; i < batch.size(); ++i) {
        const double v[5] = {batch[i].x, batch[i].y, batch[i].dx, batch[i].dy, batch[i].lambda_nm};
        for (int k = 0; k < 5; ++k) in[5 * i + k] = static_cast<float>(v[k]);
      }
      const int n = static_cast<int>(batch.size());
      library.trace_rays_raw(in.data(), rays_out.data(), std::min(n, 10000));
      std::vector<double> c_ms;
      for (int r = 0; r < repeat; ++r) {
        const double t0c = thread_cpu_ms();
        library.trace_rays_raw(in.data(), rays_out.data(), n);
        c_ms.push_back(thread_cpu_ms() - t0c);
      }
      const double ms = median(c_ms);
      j["c_target_float"] = {{"rays_per_second", batch.size() / (ms / 1000.0)},
                             {"ms", ms},
                             {"threads", 1},
                             {"build_ms", build_ms},
                             {"flags", c_options.flags}};
    }
    if (as_json) {
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    fmt::print("{}: {} variables\n", lens.name, c.num_vars);
    fmt::print("  {} time (median of {}):\n", flags.fit ? "fit" : "compile", repeat);
    for (const auto& row : compile_table)
      fmt::print("    degree {:>2}: {:>10.3f} ms, {:>6} terms, peak memory {:.1f} MB\n", row["degree"].get<int>(),
                 row["compile_ms"].get<double>(), row["terms"].get<std::size_t>(), row["peak_rss_mb"].get<double>());
    if (on_opencl)
      fmt::print("  throughput at degree {} on {}, {} rays (median of {}; build and transfers apart):\n", c.degree,
                 j["device"].get<std::string>(), batch.size(), repeat);
    auto line = [](const char* what, const json& r) {
      fmt::print("    {:<28}{:>10.3g} rays/s  (kernel {:.2f} ms, transfers {:.2f} ms, build {:.0f} ms)\n", what,
                 r["rays_per_second"].get<double>(), r["kernel_ms"].get<double>(), r["transfer_ms"].get<double>(),
                 r["build_ms"].get<double>());
    };
    if (on_opencl) {
      line("exact tracer kernel, double", exact);
      line("exact tracer kernel, float", exact_float);
      line("polynomial kernel, float", poly);
      fmt::print("    polynomial / exact: {:.2f}x (double exact), {:.2f}x (float exact)\n",
                 j["speedup_vs_exact_double"].get<double>(), j["speedup_vs_exact_float"].get<double>());
    }
    fmt::print("  CPU, one thread (per second of its CPU time): evaluate {:.3g} rays/s, exact tracer {:.3g} rays/s\n",
               j["cpu_evaluate"]["rays_per_second"].get<double>(),
               j["cpu_exact_tracer"]["rays_per_second"].get<double>());
    if (on_c)
      fmt::print("  C target, float, {} (one thread, per second of its CPU time): {:.3g} rays/s (built in {:.0f} ms)\n",
                 j["c_target_float"]["flags"].get<std::string>(), j["c_target_float"]["rays_per_second"].get<double>(),
                 j["c_target_float"]["build_ms"].get<double>());
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_bench_command() { return std::make_unique<BenchCommand>(); }

}  // namespace polyopt::cli
