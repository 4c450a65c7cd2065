// polyopt glass: look up a catalogue glass.
#include <fmt/format.h>

#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "optics/material.h"

namespace polyopt::cli {
namespace {

struct GlassCommand final : Command {
  std::string name;
  double wavelength = 587.5618;
  bool list = false;
  void setup(CLI::App* app) override {
    app->add_option("NAME", name, "Glass name, optionally MAKER:NAME");
    app->add_option("--wavelength", wavelength, "Wavelength in nm (default the d line, 587.5618)");
    app->add_flag("--list", list, "List the catalogue");
  }
  /// The absorption data the tracers use for `m`: alpha at a few wavelengths, or that there are none.
  void print_absorption(const OpticalMaterial& m) const {
    if (!m.absorbs()) {
      fmt::print("absorption: no extinction data in the catalogue; taken as transparent (alpha = 0)\n");
      return;
    }
    const auto& table = m.extinction();
    fmt::print("absorption: extinction k from the catalogue's internal transmittance, {} wavelengths {:g} to {:g} nm\n",
               table.size(), table.front().first * 1e3, table.back().first * 1e3);
    for (const double lambda : {400.0, 450.0, 500.0, 550.0, 600.0, 650.0, 700.0, wavelength}) {
      const double alpha = m.absorption_coefficient(lambda);
      fmt::print("  {:g} nm: alpha = {:.4g} /mm, internal transmittance over 10 mm {:.4f}\n", lambda, alpha,
                 m.internal_transmittance(lambda, 10.0));
    }
  }
  int run() override {
    if (list) {
      for (const auto& m : OpticalMaterial::catalogue())
        fmt::print("{}:{}\tnd {:.6f}\tvd {:.2f}\n", m.maker(), m.name(), m.nd(), m.vd());
      return 0;
    }
    if (name.empty()) throw Error("glass", "give a glass NAME or --list");
    const OpticalMaterial m(name);
    if (!m.in_range(wavelength))
      throw Error("--wavelength", fmt::format("{} nm is outside the range of {} ({:g} to {:g} nm)", wavelength,
                                              m.name(), m.min_lambda_nm(), m.max_lambda_nm()));
    fmt::print("{}{}: n({} nm) = {:.6f}; nd = {:.6f}, vd = {:.2f}; valid {:g} to {:g} nm\n",
               m.maker().empty() ? "" : m.maker() + ":", m.name(), wavelength, m.get_index(wavelength), m.nd(), m.vd(),
               m.min_lambda_nm(), m.max_lambda_nm());
    print_absorption(m);
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_glass_command() { return std::make_unique<GlassCommand>(); }

}  // namespace polyopt::cli
