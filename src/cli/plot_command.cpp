// polyopt plot: one picture of a lens as a self-contained SVG (src/plot/).
#include <fmt/format.h>

#include <filesystem>
#include <iostream>

#include "base/atomic_file.h"
#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/prescription.h"
#include "plot/plots.h"

namespace polyopt::cli {
namespace {

std::string kind_list() {
  std::string list;
  for (const auto& k : plot::plot_kinds()) list += (list.empty() ? "" : "|") + std::string(k.name);
  return list;
}

struct PlotCommand final : Command {
  std::string lens_path, kind, output;
  CompileFlags flags;
  bool as_json = false;
  CLI::App* app_ = nullptr;
  void setup(CLI::App* app) override {
    app_ = app;
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    app->add_option("--kind", kind, "What to draw: " + kind_list())->required();
    app->add_option("-o,--output", output, "The SVG file to write")->required();
    flags.add(app, false);
    app->add_flag("--spectral", flags.spectral,
                  "Draw the F and C lines beside lambda0 (the polynomials get the wavelength as fifth variable)");
    app->add_flag("--json", as_json, "Print what was drawn (geometry in mm and px) as JSON");
  }
  int run() override {
    const plot::PlotKind& k = plot::find_plot_kind(kind);
    // A flag that changes nothing is reported, so that a user never believes it did.
    if (!k.needs_polynomial)
      for (const char* flag : {"--degree", "--fit", "--max-terms", "--train-rays", "--seed", "--spectral"})
        if (app_->count(flag) > 0)
          throw Error(flag, fmt::format("--kind {} draws the exact tracer only; {} has no effect on it", k.name, flag));
    if (std::filesystem::path(output).extension() != ".svg")
      throw Error("-o", fmt::format("the output of polyopt plot is an SVG file (NAME.svg), got '{}'", output));
    const Lens lens = load_lens(lens_path);
    CompiledLens compiled;
    if (k.needs_polynomial) compiled = compile_lens(lens, flags.options());
    const plot::PlotInput input =
        plot::make_input(lens, k.needs_polynomial ? &compiled : nullptr, flags.wavelength, flags.spectral);
    const plot::Plot p = k.draw(input);
    write_file_atomically(output, p.svg);
    if (as_json) std::cout << p.data.dump(2) << "\n";
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_plot_command() { return std::make_unique<PlotCommand>(); }

}  // namespace polyopt::cli
