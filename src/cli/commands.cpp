#include "cli/commands.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "base/error.h"
#include "base/suggest.h"
#include "cli/command.h"
#include "optics/agf_catalog.h"

namespace polyopt::cli {
namespace {

/// The subcommands, in the order `polyopt --help` lists them.
struct Subcommand {
  const char* name;
  const char* help;
  std::unique_ptr<Command> (*make)();
};
const Subcommand kSubcommands[] = {
    {"compile", "Compile a lens into NAME.poly and NAME.cl", make_compile_command},
    {"import", "Convert a Zemax .zmx, Code V .seq or pbrt .dat lens file into LENS.json", make_import_command},
    {"focus", "Paraxial data: focal lengths, image distance, magnification, pupil", make_focus_command},
    {"eval", "Trace rays from a CSV file through the polynomials or the exact tracer", make_eval_command},
    {"print", "Print the equations and their statistics", make_print_command},
    {"glass", "Look up a catalogue glass", make_glass_command},
    {"validate", "Check the generated kernel against the exact tracer kernel on an OpenCL device",
     make_validate_command},
    {"bench", "Measure compile time and ray throughput (polynomial vs exact, device and CPU)", make_bench_command},
    {"devices", "List the OpenCL devices", make_devices_command},
    {"sample", "Aperture sampling: the ray from a sensor point through a stop point, and its weight",
     make_sample_command},
    {"render", "Render a chart or bokeh scene through the lens (PNG, PFM); --compare two renders", make_render_command},
    {"plot", "Draw a lens as SVG: layout, spots, fans, distortion, vignetting, error", make_plot_command},
    {"report", "Write one self-contained HTML page judging a compiled lens", make_report_command},
};

}  // namespace

int run(int argc, char** argv) {
  CLI::App app{"polyopt: compiles lens prescriptions into polynomial systems and OpenCL C"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "polyopt 0.1.0");

  // Glass catalogues for every subcommand, given before or after the subcommand's name.
  std::vector<std::string> glass_catalogs, glass_catalog_dirs;
  app.add_option("--glass-catalog", glass_catalogs,
                 "Zemax AGF glass catalogue FILE.agf, searched before the built-in one (repeatable)");
  app.add_option("--glass-catalog-dir", glass_catalog_dirs,
                 "Directory where a lens file's GCAT catalogues are looked for as NAME.agf, after the file's own "
                 "(repeatable; then POLYOPT_AGF_PATH)");
  std::vector<std::pair<CLI::App*, std::unique_ptr<Command>>> subs;
  for (const Subcommand& row : kSubcommands) {
    CLI::App* sub = app.add_subcommand(row.name, row.help);
    sub->fallthrough();
    subs.emplace_back(sub, row.make());
    subs.back().second->setup(sub);
  }
  // A first word that is no subcommand gets "did you mean", not CLI11's generic text.
  if (argc > 1 && argv[1][0] != '-') {
    std::vector<std::string> names;
    for (const Subcommand& row : kSubcommands) names.push_back(row.name);
    if (std::find(names.begin(), names.end(), argv[1]) == names.end()) {
      fmt::print(stderr, "polyopt: error: unknown subcommand '{}'{}\nRun 'polyopt --help' for more information.\n",
                 argv[1], did_you_mean(argv[1], names, 2));
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    fmt::print(stderr, "polyopt: error: {}\nRun 'polyopt --help' for more information.\n", e.what());
    return 2;
  }
  try {
    for (const std::string& path : glass_catalogs) load_glass_catalog(path);
    for (const std::string& dir : glass_catalog_dirs) add_glass_catalog_dir(dir);
    for (auto& [sub, command] : subs)
      if (sub->parsed()) return command->run();
  } catch (const Error& e) {
    std::fflush(stdout);
    fmt::print(stderr, "polyopt: error: {}\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fflush(stdout);
    fmt::print(stderr, "polyopt: error: internal: {}\n", e.what());
    return 1;
  }
  return 2;
}

}  // namespace polyopt::cli
