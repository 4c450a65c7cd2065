// polyopt print: the equations of a compiled lens.
#include <fmt/format.h>

#include <sstream>

#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/compiler.h"
#include "compile/prescription.h"
#include "emit/blob.h"
#include "poly/format.h"

namespace polyopt::cli {
namespace {

void print_sparse(const char* label, const SparsePoly& p) {
  std::ostringstream os;
  os << p;
  fmt::print("{} = {}\n", label, os.str());
}

struct PrintCommand final : Command {
  std::string input;
  CompileFlags flags;
  void setup(CLI::App* app) override {
    app->add_option("LENS", input, "LENS.json or NAME.poly")->required();
    flags.add(app);
  }
  int run() override {
    const CompiledLens c = looks_like_blob(input) ? load_blob(input) : compile_lens(load_lens(input), flags.options());
    fmt::print("# {}: degree {}, variables x0 = x, x1 = y, x2 = dx, x3 = dy{}; lambda0 {} nm\n", c.name, c.degree,
               c.num_vars == 5 ? ", x4 = lambda - lambda0 (nm)" : "", c.wavelength_nm);
    const char* names[4] = {"x'", "y'", "dx'", "dy'"};
    std::size_t total = 0;
    for (int k = 0; k < 4; ++k) {
      print_sparse(names[k], c.main[k]);
      total += c.main[k].num_terms();
    }
    print_sparse("transmittance", c.modulation);
    for (const auto& a : c.apertures) {
      const std::string obscuration =
          a.obscuration > 0 ? fmt::format(", central obscuration {} mm", a.obscuration) : std::string();
      const std::string label =
          a.stop ? fmt::format("stop (surface {}, radius {} mm{})", a.surface, a.radius, obscuration)
                 : fmt::format("rim of surface {} (radius {} mm{})", a.surface, a.radius, obscuration);
      print_sparse((label + ": x").c_str(), a.x);
      print_sparse((label + ": y").c_str(), a.y);
    }
    fmt::print("# {} terms in the ray map, {} in the transmittance, {} apertures\n", total, c.modulation.num_terms(),
               c.apertures.size());
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_print_command() { return std::make_unique<PrintCommand>(); }

}  // namespace polyopt::cli
