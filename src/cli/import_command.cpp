// polyopt import: a Zemax, Code V or pbrt lens file as a polyopt prescription (LENS.json).
#include <fmt/format.h>

#include <iostream>

#include "base/atomic_file.h"
#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/import/lens_import.h"
#include "compile/prescription.h"

namespace polyopt::cli {
namespace {

struct ImportCommand final : Command {
  std::string input, out_path, format;
  void setup(CLI::App* app) override {
    app->add_option("FILE", input, "Lens file: .zmx (Zemax), .seq (Code V), .dat (pbrt); - = standard input")
        ->required();
    app->add_option("-o,--output", out_path, "Output prescription LENS.json (- = standard output)")->required();
    app->add_option("--format", format, "zmx, seq or pbrt (default: from the extension)");
  }
  int run() override {
    const std::string bytes = read_input(input);
    const std::string where = input_name(input);
    const LensFormat f = lens_format_of(input, format, bytes);
    if (f == LensFormat::json) throw Error(where, "is a JSON prescription already (import reads .zmx, .seq, .dat)");
    const ImportedLens imported = import_lens(bytes, where, f);
    const std::string text = imported.prescription.dump(2) + "\n";
    // The prescription must load as it is written: the same checks as every command's.
    const Lens lens = parse_lens(text, where + " (imported)");
    for (const std::string& note : imported.notes) fmt::print(stderr, "polyopt: note: {}\n", note);
    for (const std::string& warning : imported.warnings) fmt::print(stderr, "polyopt: warning: {}\n", warning);
    if (out_path == "-")
      std::cout << text;
    else
      write_file_atomically(out_path, text);
    const ParaxialData p = paraxial(lens, lens.wavelength_nm);
    fmt::print(stderr, "polyopt: imported {} surfaces of '{}': EFL {:.4f} mm at {} nm, stop surface {}\n",
               lens.surfaces.size(), lens.name, p.y.efl, lens.wavelength_nm, aperture_stop(lens));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_import_command() { return std::make_unique<ImportCommand>(); }

}  // namespace polyopt::cli
