// polyopt devices: the OpenCL devices.
#include <fmt/format.h>

#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "device/opencl_host.h"

namespace polyopt::cli {
namespace {

struct DevicesCommand final : Command {
  void setup(CLI::App*) override {}
  int run() override {
    const auto devices = list_devices();
    if (devices.empty()) {
      fmt::print("no OpenCL devices (install pocl-opencl-icd for the CPU device)\n");
      return 1;
    }
    for (const auto& d : devices) fmt::print("{}\n", d.to_string());
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_devices_command() { return std::make_unique<DevicesCommand>(); }

}  // namespace polyopt::cli
