// One subcommand of polyopt: its options and its action. Each lives in its own file,
// src/cli/NAME_command.cpp, and is one row of the table in commands.cpp.
#pragma once

#include <CLI/CLI.hpp>

#include <memory>

namespace polyopt::cli {

class Command {
 public:
  virtual ~Command() = default;
  /// Declares the options and positionals on the subcommand's CLI11 app.
  virtual void setup(CLI::App* app) = 0;
  /// Runs after a successful parse; returns the exit status. Throws polyopt::Error on bad input.
  virtual int run() = 0;
};

std::unique_ptr<Command> make_compile_command();
std::unique_ptr<Command> make_focus_command();
std::unique_ptr<Command> make_eval_command();
std::unique_ptr<Command> make_print_command();
std::unique_ptr<Command> make_glass_command();
std::unique_ptr<Command> make_validate_command();
std::unique_ptr<Command> make_bench_command();
std::unique_ptr<Command> make_devices_command();
std::unique_ptr<Command> make_sample_command();
std::unique_ptr<Command> make_render_command();
std::unique_ptr<Command> make_plot_command();
std::unique_ptr<Command> make_report_command();
std::unique_ptr<Command> make_import_command();

}  // namespace polyopt::cli
