// polyopt eval: rays from a CSV file through the polynomials or the exact tracer, streamed in blocks.
#include <fmt/format.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>

#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "base/atomic_file.h"
#include "base/parallel.h"
#include "compile/compiler.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "compile/ray_csv.h"
#include "emit/blob.h"
#include "optics/tracer.h"

namespace polyopt::cli {
namespace {

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void on_interrupt(int) {
  g_interrupted = 1;
  remove_pending_outputs();
  std::_Exit(130);
}

struct EvalCommand final : Command {
  std::string input, rays_path, out_path;
  bool exact = false, verbose = false;
  int threads = 0;
  CompileFlags flags;
  void setup(CLI::App* app) override {
    app->add_option("LENS", input, "LENS.json (compiled on the fly) or NAME.poly")->required();
    app->add_option("RAYS.csv", rays_path, "Rays: header x,y,dx,dy[,lambda_nm]; - = standard input")->required();
    app->add_option("-o,--output", out_path, "Output CSV (default or -: standard output)");
    app->add_flag("--exact", exact, "Use the exact tracer instead of the polynomials");
    app->add_option("--threads", threads, "CPU threads for the rays (default: all)");
    app->add_flag("--verbose", verbose, "Print the time spent parsing, evaluating and writing to standard error");
    flags.add(app, false);
  }
  int run() override {
    if (threads < 0 || threads > 1024)
      throw Error("--threads", fmt::format("must be between 1 and 1024 (0 = all cores), got {}", threads));
    const unsigned n_threads = threads == 0 ? hardware_threads() : static_cast<unsigned>(threads);
    Lens lens;
    CompiledLens compiled;
    double lambda0 = 550;
    if (input == "-" && rays_path == "-") throw Error("eval", "LENS and RAYS.csv cannot both be standard input (-)");
    if (input != "-" && looks_like_blob(input)) {
      if (exact) throw Error(input, "--exact needs the prescription (LENS.json), not a compiled blob");
      compiled = load_blob(input);
      lambda0 = compiled.wavelength_nm;
    } else {
      lens = load_lens(input);
      lambda0 = std::isnan(flags.wavelength) ? lens.wavelength_nm : flags.wavelength;
      if (!exact) compiled = compile_lens(lens, flags.options());
    }
    std::unique_ptr<BatchEvaluator> evaluator;
    if (!exact) evaluator = std::make_unique<BatchEvaluator>(compiled);
    // "-": the rays come from standard input.
    std::ifstream file;
    std::istream* rays_in = &std::cin;
    if (rays_path != "-") {
      file.open(rays_path);
      if (!file) throw Error(rays_path, std::string("cannot open: ") + std::strerror(errno));
      rays_in = &file;
    }
    RayCsvReader reader(*rays_in, input_name(rays_path), lambda0);
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
    std::unique_ptr<AtomicOutput> output;
    if (!out_path.empty() && out_path != "-") output = std::make_unique<AtomicOutput>(out_path);
    std::ostream& out = output ? output->stream() : std::cout;
    write_result_header(out);
    // Rays go through in blocks: memory stays bounded whatever the file's size, and the
    // polynomials are evaluated a block at a time by the vectorised evaluator, split across the
    // threads (a block large enough to be worth it: some milliseconds of evaluation).
    constexpr std::size_t kBlock = 65536;
    std::vector<RayIn> block;
    std::vector<TraceResult> results(kBlock);
    // Where the time goes (--verbose): reading and checking rays, tracing them, writing rows.
    using clock = std::chrono::steady_clock;
    clock::duration parse_time{}, evaluate_time{}, write_time{};
    auto flush = [&] {
      const auto t0 = clock::now();
      if (exact)
        parallel_chunks(block.size(), n_threads, 1, 256, [&](std::size_t begin, std::size_t end) {
          for (std::size_t i = begin; i < end; ++i) results[i] = trace_exact(lens, block[i]);
        });
      else
        evaluator->evaluate(block.data(), block.size(), results.data(), n_threads);
      const auto t1 = clock::now();
      for (std::size_t i = 0; i < block.size(); ++i) write_result_row(out, results[i]);
      evaluate_time += t1 - t0;
      write_time += clock::now() - t1;
      block.clear();
    };
    // The wavelengths where every glass of the prescription has a valid dispersion formula: a ray
    // outside them is an error, not an extrapolated index.
    double lambda_min = 0, lambda_max = INFINITY;
    for (const Surface& surface : lens.surfaces) {
      lambda_min = std::max(lambda_min, surface.material.min_lambda_nm());
      lambda_max = std::min(lambda_max, surface.material.max_lambda_nm());
    }
    RayIn ray;
    std::size_t rays = 0, outside = 0;
    auto parse_start = clock::now();
    while (reader.next(ray)) {
      if (reader.has_wavelength() && !(ray.lambda_nm >= lambda_min && ray.lambda_nm <= lambda_max))
        throw Error(
            input_name(rays_path) + ":" + std::to_string(reader.line()),
            fmt::format("lambda_nm {} is outside the range where the lens's glasses are defined ({:g} to {:g} nm)",
                        ray.lambda_nm, lambda_min, lambda_max));
      if (!exact && compiled.num_vars == 4 && reader.has_wavelength() && ray.lambda_nm != compiled.wavelength_nm)
        throw Error(input_name(rays_path) + ":" + std::to_string(reader.line()),
                    fmt::format("rays at {} nm, but the polynomials are for {} nm only (compile with --spectral)",
                                ray.lambda_nm, compiled.wavelength_nm));
      outside += !exact && !in_domain(compiled, ray);
      ++rays;
      block.push_back(ray);
      if (block.size() == kBlock) {
        parse_time += clock::now() - parse_start;
        flush();
        parse_start = clock::now();
      }
    }
    parse_time += clock::now() - parse_start;
    flush();
    const auto commit_start = clock::now();
    if (output) output->commit();
    out.flush();
    write_time += clock::now() - commit_start;
    if (verbose) {
      auto ms = [](clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
      const double parse = ms(parse_time), evaluate = ms(evaluate_time), write = ms(write_time);
      const char* bound = evaluate >= parse + write ? "evaluating" : "parsing and writing";
      fmt::print(stderr,
                 "polyopt: eval: {} rays: parse {:.1f} ms, {} {:.1f} ms ({} thread{}), write {:.1f} ms; bound by "
                 "{}\n",
                 rays, parse, exact ? "exact trace" : "evaluate", evaluate, n_threads, n_threads == 1 ? "" : "s", write,
                 bound);
    }
    // A fit is evaluated outside its domain too (where a renderer would extrapolate), but says so.
    if (outside > 0)
      fmt::print(stderr, "polyopt: {} of {} rays lie outside the domain the polynomials were fitted on ({})\n", outside,
                 rays, compiled.domain.describe(compiled.num_vars));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_eval_command() { return std::make_unique<EvalCommand>(); }

}  // namespace polyopt::cli
