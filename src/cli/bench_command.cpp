// polyopt bench: compile time, ray throughput, and how far each kernel is from the machine's
// limit (its roofline: device/calibration.h).
#include <fmt/format.h>

#include <sys/resource.h>
#include <algorithm>
#include <chrono>
#include <iostream>

#include "base/error.h"
#include "base/numbers.h"
#include "base/parallel.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/compiler.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "compile/ray_set.h"
#include "emit/spelling.h"
#include "compile/eval_plan.h"
#include "device/c_target.h"
#include "device/calibration.h"
#include "device/exact_device.h"
#include "device/opencl_host.h"
#include "device/validate.h"

namespace polyopt::cli {
namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? kNaN : v[v.size() / 2];
}

/// CPU time of this thread (ms): the CPU figures count the time the thread ran, so another
/// process on the machine does not inflate them.
double thread_cpu_ms() { return 1e3 * thread_cpu_seconds(); }

json peak_json(const PeakRates& p) {
  return json{{"where", p.where},
              {"fma_per_second", p.fma_per_second},
              {"divisions_per_second", p.divisions_per_second},
              {"bytes_per_second", p.bytes_per_second}};
}

/// Adds to a kernel's object what it costs per ray, its roofline on `peak` (named `peak_name`
/// in device_peak) and the fraction of it the kernel reached.
void add_roofline(json& kernel, const PlanOperations& ops, double bytes_per_ray, const PeakRates& peak,
                  const std::string& peak_name) {
  const Roofline r = roofline(ops, bytes_per_ray, peak);
  kernel["fma_per_ray"] = ops.fma;
  kernel["other_flops_per_ray"] = ops.other;
  kernel["sqrt_div_per_ray"] = ops.sqrt_div;
  kernel["flops_per_ray"] = ops.flops();
  kernel["bytes_per_ray"] = bytes_per_ray;
  kernel["roofline_rays_per_second"] = r.bound();
  kernel["roofline_limit"] = r.limit();
  kernel["roofline_fraction"] = kernel["rays_per_second"].get<double>() / r.bound();
  kernel["peak"] = peak_name;
}

void print_roofline(const json& k) {
  fmt::print(
      "      {}{:.0f} fma + {:.0f} other flops + {:.0f} sqrt/div, {:.0f} bytes per ray: bound {:.3g} rays/s ({}), "
      "reached {:.1f}%\n",
      k.contains("operation_count") ? "estimated " : "", k["fma_per_ray"].get<double>(),
      k["other_flops_per_ray"].get<double>(), k["sqrt_div_per_ray"].get<double>(), k["bytes_per_ray"].get<double>(),
      k["roofline_rays_per_second"].get<double>(), k["roofline_limit"].get<std::string>(),
      100 * k["roofline_fraction"].get<double>());
}

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

struct BenchCommand final : Command {
  std::string lens_path, device;
  CompileFlags flags;
  int rays = 1000000, repeat = 5, max_degree = 11, threads = 1;
  bool as_json = false, ghosts = false;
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
    app->add_option("--threads", threads,
                    "Also time the CPU evaluator on this many threads (0 = all cores) against one, by the wall "
                    "clock (default 1: one thread only, by its CPU time)")
        ->check(CLI::Range(0, 1024));
    app->add_flag("--json", as_json, "Print JSON");
    app->add_flag("--ghosts", ghosts,
                  "Also time each ghost through PREFIX_ghost_trace_rays of the lens compiled with its ghosts "
                  "(OpenCL, float)");
  }
  int run() override {
    using clock = std::chrono::steady_clock;
    const std::vector<Target> chosen = parse_targets(targets, "--target");
    const bool on_opencl = std::count(chosen.begin(), chosen.end(), Target::opencl) > 0;
    const bool on_c = std::count(chosen.begin(), chosen.end(), Target::c) > 0;
    const Lens lens = load_lens(lens_path);
    const unsigned n_threads = threads == 0 ? hardware_threads() : static_cast<unsigned>(threads);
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
    // What each kernel costs per ray, counted from the plan it is written from (the exact tracer:
    // estimated per surface), and the bytes it moves: rays in and out (emit/emitter.h: 5 reals
    // in, 6 out; the exact kernel: device/exact_device.h).
    const PlanOperations kernel_ops = count_operations(make_eval_plan(c), kEmittedArithmetic);
    const PlanOperations exact_ops = estimate_exact_operations(reference.lens);
    const double kernel_bytes = (5 + 6) * sizeof(float);
    auto exact_bytes = [](std::size_t real) { return double((kDeviceRayInReals + kDeviceRayOutReals) * real); };
    json device_peak = json::object();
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
      // The same arithmetic on vector types, kKernelLanes rays per work item: interleaved as
      // above, and as structure of arrays.
      json poly_lanes = device_rate([&](DeviceTimings* t) {
        trace_polynomial_device(context, c, batch, false, t, RayLayout::interleaved_lanes);
      });
      json poly_soa =
          device_rate([&](DeviceTimings* t) { trace_polynomial_device(context, c, batch, false, t, RayLayout::soa); });
      j["device"] = context.info().to_string();
      const PeakRates float_peak = measure_opencl_peaks(context, false);
      device_peak["opencl_float"] = peak_json(float_peak);
      add_roofline(poly, kernel_ops, kernel_bytes, float_peak, "opencl_float");
      add_roofline(poly_lanes, kernel_ops, kernel_bytes, float_peak, "opencl_float");
      add_roofline(poly_soa, kernel_ops, kernel_bytes, float_peak, "opencl_float");
      poly_lanes["rays_per_work_item"] = poly_soa["rays_per_work_item"] = kKernelLanes;
      j["polynomial_kernel_float_lanes"] = poly_lanes;
      j["polynomial_kernel_float_soa"] = poly_soa;
      add_roofline(exact_float, exact_ops, exact_bytes(sizeof(float)), float_peak, "opencl_float");
      if (context.info().fp64) {
        const PeakRates double_peak = measure_opencl_peaks(context, true);
        device_peak["opencl_double"] = peak_json(double_peak);
        add_roofline(exact, exact_ops, exact_bytes(sizeof(double)), double_peak, "opencl_double");
      }
      // The surface table is read by every ray too, but is the same for all: from the cache.
      const double table_reals = double(reference.lens.surfaces.size()) * kDeviceSurfaceReals;
      exact["operation_count"] = exact_float["operation_count"] = "estimate";
      exact["cached_bytes_per_ray"] = table_reals * sizeof(double);
      exact_float["cached_bytes_per_ray"] = table_reals * sizeof(float);
      j["exact_kernel_double"] = exact;
      j["exact_kernel_float"] = exact_float;
      j["polynomial_kernel_float"] = poly;
      j["speedup_vs_exact_double"] = poly["rays_per_second"].get<double>() / exact["rays_per_second"].get<double>();
      j["speedup_vs_exact_float"] =
          poly["rays_per_second"].get<double>() / exact_float["rays_per_second"].get<double>();
      if (ghosts) {
        // Every ghost from one program, as compile --ghosts emits it, on the same rays (the code
        // has no branches: a blocked ray costs what a passing one does).
        CompiledLens with_ghosts = c;
        with_ghosts.ghosts = compile_ghosts(lens, flags.options());
        json list = json::array();
        double ghost_seconds = 0;
        for (std::size_t g = 0; g < with_ghosts.ghosts.size(); ++g) {
          const CompiledGhost& ghost = with_ghosts.ghosts[g];
          json row = device_rate([&](DeviceTimings* t) {
            trace_polynomial_device(context, with_ghosts, batch, false, t, RayLayout::interleaved, static_cast<int>(g));
          });
          row["surfaces"] = {ghost.path.first, ghost.path.second};
          row["terms"] = total_terms(ghost.system);
          add_roofline(row, count_operations(make_eval_plan(ghost.system), kEmittedArithmetic), kernel_bytes,
                       float_peak, "opencl_float");
          ghost_seconds += row["kernel_ms"].get<double>() / 1000.0;
          list.push_back(row);
        }
        j["ghost_kernels_float"] = list;
        // All ghosts of one ray: what a flare renderer pays per ray it traces through every ghost.
        j["all_ghosts_rays_per_second"] = ghost_seconds > 0 ? batch.size() / ghost_seconds : 0.0;
      }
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
    const PeakRates cpu_double_peak = measure_cpu_peaks(true, 1);
    device_peak["cpu_double_1_thread"] = peak_json(cpu_double_peak);
    const PlanOperations evaluator_ops = count_operations(evaluator.plan(), kEvaluatorArithmetic);
    const double evaluator_bytes = double(sizeof(RayIn) + sizeof(TraceResult));
    add_roofline(j["cpu_evaluate"], evaluator_ops, evaluator_bytes, cpu_double_peak, "cpu_double_1_thread");
    if (n_threads > 1) {
      // Scaling: one thread and n_threads by the wall clock, on the same rays, alternately (so
      // that a change of load on the machine falls on both).
      std::vector<double> one_ms, many_ms;
      for (int r = 0; r < repeat; ++r)
        for (unsigned t : {1u, n_threads}) {
          const auto start = clock::now();
          evaluator.evaluate(batch.data(), batch.size(), out.data(), t);
          (t == 1 ? one_ms : many_ms)
              .push_back(std::chrono::duration<double, std::milli>(clock::now() - start).count());
        }
      const double one = median(one_ms), many = median(many_ms);
      json threaded{{"rays_per_second", batch.size() / (many / 1000.0)},
                    {"ms", many},
                    {"threads", n_threads},
                    {"one_thread_rays_per_second", batch.size() / (one / 1000.0)},
                    {"scaling", one / many}};
      const PeakRates many_peak = measure_cpu_peaks(true, n_threads);
      const std::string name = fmt::format("cpu_double_{}_threads", n_threads);
      device_peak[name] = peak_json(many_peak);
      add_roofline(threaded, evaluator_ops, evaluator_bytes, many_peak, name);
      j["cpu_evaluate_threads"] = threaded;
    }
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
      const PeakRates cpu_float_peak = measure_cpu_peaks(false, 1);
      device_peak["cpu_float_1_thread"] = peak_json(cpu_float_peak);
      add_roofline(j["c_target_float"], kernel_ops, kernel_bytes, cpu_float_peak, "cpu_float_1_thread");
    }
    j["device_peak"] = device_peak;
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
      if (exact.contains("roofline_fraction")) print_roofline(exact);
      line("exact tracer kernel, float", exact_float);
      print_roofline(exact_float);
      line("polynomial kernel, float", poly);
      print_roofline(poly);
      line("  on vectors, interleaved", j["polynomial_kernel_float_lanes"]);
      print_roofline(j["polynomial_kernel_float_lanes"]);
      line("  on vectors, SoA", j["polynomial_kernel_float_soa"]);
      print_roofline(j["polynomial_kernel_float_soa"]);
      fmt::print("    polynomial / exact: {:.2f}x (double exact), {:.2f}x (float exact)\n",
                 j["speedup_vs_exact_double"].get<double>(), j["speedup_vs_exact_float"].get<double>());
      if (j.contains("ghost_kernels_float")) {
        fmt::print("  ghosts, float, through PREFIX_ghost_trace_rays of one program ({} ghosts):\n",
                   j["ghost_kernels_float"].size());
        for (const json& g : j["ghost_kernels_float"])
          fmt::print("    [{}, {}] {:>5} terms {:>10.3g} rays/s  (kernel {:.2f} ms, {:.2g} of the roofline)\n",
                     g["surfaces"][0].get<int>(), g["surfaces"][1].get<int>(), g["terms"].get<std::size_t>(),
                     g["rays_per_second"].get<double>(), g["kernel_ms"].get<double>(),
                     g["roofline_fraction"].get<double>());
        fmt::print("    every ghost of a ray: {:.3g} rays/s\n", j["all_ghosts_rays_per_second"].get<double>());
      }
    }
    fmt::print("  CPU, one thread (per second of its CPU time): evaluate {:.3g} rays/s, exact tracer {:.3g} rays/s\n",
               j["cpu_evaluate"]["rays_per_second"].get<double>(),
               j["cpu_exact_tracer"]["rays_per_second"].get<double>());
    fmt::print("    evaluate:\n");
    print_roofline(j["cpu_evaluate"]);
    if (j.contains("cpu_evaluate_threads")) {
      const json& t = j["cpu_evaluate_threads"];
      fmt::print("  CPU evaluate on {} threads (wall clock): {:.3g} rays/s, {:.2f}x one thread ({:.3g} rays/s)\n",
                 t["threads"].get<unsigned>(), t["rays_per_second"].get<double>(), t["scaling"].get<double>(),
                 t["one_thread_rays_per_second"].get<double>());
      print_roofline(t);
    }
    if (on_c) {
      fmt::print("  C target, float, {} (one thread, per second of its CPU time): {:.3g} rays/s (built in {:.0f} ms)\n",
                 j["c_target_float"]["flags"].get<std::string>(), j["c_target_float"]["rays_per_second"].get<double>(),
                 j["c_target_float"]["build_ms"].get<double>());
      print_roofline(j["c_target_float"]);
    }
    fmt::print("  measured peaks (calibration kernels, best of 5):\n");
    for (const auto& [name, p] : device_peak.items())
      fmt::print("    {:<20} {:.3g} fma/s, {:.3g} divisions/s, {:.3g} bytes/s  ({})\n", name,
                 p["fma_per_second"].get<double>(), p["divisions_per_second"].get<double>(),
                 p["bytes_per_second"].get<double>(), p["where"].get<std::string>());
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_bench_command() { return std::make_unique<BenchCommand>(); }

}  // namespace polyopt::cli
