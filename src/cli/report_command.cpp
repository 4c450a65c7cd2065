// polyopt report: one self-contained HTML page judging a compiled lens (src/plot/report.h).
#include <fmt/format.h>

#include <filesystem>

#include "base/atomic_file.h"
#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/prescription.h"
#include "plot/report.h"

namespace polyopt::cli {
namespace {

struct ReportCommand final : Command {
  std::string lens_path, output;
  CompileFlags flags;
  int rays = 2000;
  void setup(CLI::App* app) override {
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    app->add_option("-o,--output", output, "The HTML file to write")->required();
    flags.add(app, false);
    app->add_flag("--spectral", flags.spectral,
                  "Draw the F and C lines beside lambda0 (the polynomials get the wavelength as fifth variable)");
    app->add_option("--rays", rays, "Approximate number of rays of the accuracy table (default 2000)")
        ->check(CLI::Range(1, 10000000));
  }
  int run() override {
    const std::string ext = std::filesystem::path(output).extension().string();
    if (ext != ".html" && ext != ".htm")
      throw Error("-o", fmt::format("the output of polyopt report is an HTML file (NAME.html), got '{}'", output));
    const Lens lens = load_lens(lens_path);
    const CompiledLens compiled = compile_lens(lens, flags.options());
    plot::ReportInput report;
    report.lens = &lens;
    report.compiled = &compiled;
    // The accuracy is measured on the CPU (double precision), not on an OpenCL device: a report
    // must be writable anywhere; `polyopt validate` measures the generated kernel on a device.
    report.accuracy = standard_accuracy(lens, compiled, rays);
    report.accuracy_source = fmt::format(
        "measured on the CPU in double precision over the standard ray set ({} rays; polyopt validate measures "
        "the generated OpenCL kernel on a device)",
        report.accuracy.rays);
    const plot::PlotInput input = plot::make_input(lens, &compiled, flags.wavelength, flags.spectral);
    for (const plot::PlotKind& kind : plot::plot_kinds()) report.plots.emplace_back(&kind, kind.draw(input));
    write_file_atomically(output, plot::html_report(report));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_report_command() { return std::make_unique<ReportCommand>(); }

}  // namespace polyopt::cli
