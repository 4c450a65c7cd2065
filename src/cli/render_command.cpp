// polyopt render: a picture of a scene through the compiled lens (on an OpenCL device, or the
// CPU reference) or the exact lens (CPU), and --compare, the RMS and PSNR between two renders.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/compiler.h"
#include "compile/eval_plan.h"
#include "compile/prescription.h"
#include "compile/sampling.h"
#include "render/image.h"
#include "device/opencl_host.h"
#include "emit/sampling_emitter.h"
#include "emit/spelling.h"
#include "render/device_renderer.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "render/scene_file.h"

namespace polyopt::cli {
namespace {

struct RenderCommand final : Command {
  std::string input, out_png, out_pfm, scene = "chart", device;
  bool cpu = false, ghosts = false;
  std::vector<std::string> compare;
  double max_rms = NAN, fstop = NAN, exposure = 0;
  RenderOptions options;
  CompileFlags flags;
  CLI::Option* compare_option = nullptr;
  void setup(CLI::App* app) override {
    app->add_option("LENS", input, "LENS.json");
    app->add_option("--scene", scene,
                    "chart (resolution and distortion chart at the focus), "
                    "bokeh (disc lights), flare (two suns, in and just outside the field, with every ghost) or "
                    "SCENE.json (textured planes, disc and point lights; docs/scenes.md)");
    app->add_option("-o,--output", out_png, "The picture, PNG (sRGB)");
    app->add_option("--raw", out_pfm, "The picture as linear floats, PFM");
    app->add_option("--width", options.width, "Pixels across (default 360)");
    app->add_option("--height", options.height, "Pixels down (default: the sensor's aspect)");
    app->add_option("--spp", options.spp, "Samples per pixel (default 16)");
    app->add_option("--fstop", fstop, "Stop down to this f-number (no recompile)");
    app->add_option("--exposure", exposure, "PNG exposure in stops (pixel values times 2^exposure; default 0)");
    app->add_flag("--exact", options.exact,
                  "Aim every ray with the exact tracer instead of the polynomials (on the CPU)");
    app->add_option("--device", device, "OpenCL device: P:D, or part of its name (default: PoCL's CPU)");
    app->add_flag("--cpu", cpu, "Render the polynomials on the CPU (the reference renderer) instead of the device");
    app->add_flag("--double", options.double_precision, "Run the device kernel in double (default float)");
    app->add_option("--threads", options.threads, "CPU threads of --cpu and --exact (default: all)");
    app->add_flag("--ghosts", ghosts,
                  "Add the point lights' ghosts (every two-reflection path, compiled like the lens; the "
                  "default with --scene flare)");
    compare_option =
        app->add_option("--compare", compare, "A.pfm B.pfm: print the RMS and PSNR between two renders")->expected(2);
    app->add_option("--max-rms", max_rms, "With --compare: exit 1 when the RMS is above this");
    flags.add(app, true);
  }
  int run_compare() {
    const Image a = read_pfm(compare[0]), b = read_pfm(compare[1]);
    const ImageDifference d = compare_images(a, b);
    fmt::print("rms {:.6g}  peak {:.6g}  psnr {:.2f} dB\n", d.rms, d.peak, d.psnr_db);
    return std::isnan(max_rms) || d.rms <= max_rms ? 0 : 1;
  }
  int run() override {
    if (!compare.empty()) {
      if (!input.empty()) throw Error("--compare", "takes two PFM files and no LENS");
      return run_compare();
    }
    if (!std::isnan(max_rms)) throw Error("--max-rms", "only with --compare");
    if (input.empty()) throw Error("render", "LENS.json is required (or --compare A.pfm B.pfm)");
    if (out_png.empty() && out_pfm.empty()) throw Error("-o", "give the output: -o IMAGE.png and/or --raw IMAGE.pfm");
    if (looks_like_blob(input)) throw Error(input, "render needs the prescription (LENS.json)");
    Scene scene_file;
    if (is_scene_file(scene)) {
      scene_file = load_scene_file(scene);
      options.scene_file = &scene_file;
    } else {
      options.scene = parse_scene(scene, "--scene");
    }
    options.seed = flags.seed;  // --seed: the sensor and stop points (and a
                                // fit's training rays)
    const Lens lens = load_lens(input);
    CompiledLens compiled = compile_lens(lens, flags.options());
    // The flare: every ghost compiled as the lens is (--exact traces their paths exactly).
    if (ghosts || (!options.scene_file && options.scene == SceneKind::flare))
      compiled.ghosts = compile_ghosts(lens, flags.options());
    options.stop_scale = std::isnan(fstop) ? 1.0 : stop_scale_for_fstop(compiled, fstop, "--fstop");
    const bool on_cpu = options.exact || cpu;
    if (on_cpu && !device.empty())
      throw Error("--device", options.exact ? "--exact runs on the CPU" : "--cpu renders on the CPU");
    if (on_cpu && options.double_precision) throw Error("--double", "is for the device kernel (the CPU is double)");
    const bool tty = isatty(fileno(stderr));
    const auto start = std::chrono::steady_clock::now();
    RenderStats stats;
    const RenderPlan plan = plan_render(lens, compiled, options);
    const double total = static_cast<double>(plan.width) * plan.height * options.spp * plan.channels;
    auto progress = [&](double done) {
      const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (!tty || t < 1) return;
      fmt::print(stderr, "\rpolyopt: {:.3g} of {:.3g} samples, {:.3g} samples/s, {:.0f} s left   ", done * total, total,
                 done * total / t, t / done - t);
    };
    std::unique_ptr<OpenCLContext> context;
    if (!on_cpu) context = std::make_unique<OpenCLContext>(device);
    const Image image = on_cpu ? render(lens, compiled, options, &stats, progress)
                               : render_device(*context, lens, compiled, options, &stats, progress);
    if (tty && stats.seconds >= 1) fmt::print(stderr, "\n");
    if (!out_pfm.empty()) write_pfm(image, out_pfm);
    if (!out_png.empty()) write_png(image, out_png, exposure);
    fmt::print(stderr,
               "polyopt: {} x {} px, {} samples ({:.1f} % with weight), {:.2f} "
               "s, {:.3g} samples/s{}{}\n",
               image.width, image.height, stats.samples, 100.0 * stats.valid / std::max<std::size_t>(1, stats.samples),
               stats.seconds, stats.samples / std::max(1e-9, stats.seconds),
               on_cpu ? " on the CPU"
                      : fmt::format(" ({:.3g} samples/s in the kernel) on {}",
                                    stats.samples / std::max(1e-9, stats.kernel_seconds), context->info().to_string()),
               options.exact ? "" : fmt::format(", {:.2f} Newton steps per sample", stats.mean_iterations));
    if (!options.exact && !on_cpu) {
      // What the lens costs each sample in the kernel, against one trace (as bench counts it):
      // Newton evaluates once after the start and once per step, then the direction's Jacobian
      // and one trace (the rims and the transmittance).
      const SamplingOperations s = count_sampling_operations(compiled);
      const double trace = count_operations(make_eval_plan(compiled), kEmittedArithmetic).flops();
      fmt::print(stderr,
                 "polyopt: flops (count_operations): {:.0f} per Newton evaluation, {:.0f} for the weight's "
                 "Jacobian, {:.0f} per trace; a sample at {:.2f} steps about {:.0f}, {:.1f} traces\n",
                 s.newton.flops(), s.direction.flops(), trace, stats.mean_iterations,
                 (1 + stats.mean_iterations) * s.newton.flops() + s.direction.flops() + trace,
                 ((1 + stats.mean_iterations) * s.newton.flops() + s.direction.flops() + trace) / trace);
    }
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_render_command() { return std::make_unique<RenderCommand>(); }

}  // namespace polyopt::cli
