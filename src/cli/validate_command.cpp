// polyopt validate: the generated kernel against the exact tracer kernel on an OpenCL device.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/prescription.h"
#include "device/opencl_host.h"
#include "device/validate.h"
#include "optics/ghost.h"

namespace polyopt::cli {
namespace {

json validation_json(const ValidationReport& r) {
  json j{{"lens", r.lens},
         {"method", r.fitted ? "fit" : "taylor"},
         {"degree", r.degree},
         {"variables", r.num_vars},
         {"precision", r.double_precision ? "double" : "float"},
         {"device", r.device}};
  if (r.fitted) j["train_rms_um"] = finite_or_null(r.train_rms_um);
  const json accuracy = accuracy_json(r.accuracy);
  for (const auto& item : accuracy.items()) j[item.key()] = item.value();
  j["field_points"] = r.field_points;
  j["dropped_field_points"] = r.dropped_field_points;
  j["dropped_field_fractions"] = r.dropped_fields;
  j["pupil_rays"] = r.pupil_rays;
  j["dropped_pupil_rays"] = r.dropped_pupil_rays;
  j["terms"] = r.total_terms;
  j["compile_ms"] = r.compile_ms;
  j["float_vs_double_max_um"] = finite_or_null(r.float_vs_double_max_um);
  return j;
}

struct ValidateCommand final : Command {
  std::string lens_path, device;
  CompileFlags flags;
  int rays = 4000;
  bool as_json = false, double_precision = false, ghosts = false;
  double max_rms = NAN, max_rms_80 = NAN, max_p99 = NAN, max_error = NAN, min_agreement = NAN;
  void setup(CLI::App* app) override {
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    flags.add(app);
    app->add_option("--rays", rays, "Approximate number of rays in the standard set (default 4000)")
        ->check(CLI::Range(1, 10000000));
    app->add_option("--device", device, "OpenCL device: P:D, or part of its name (default: PoCL's CPU)");
    app->add_flag("--double", double_precision, "Run the polynomial kernel in double (default float)");
    app->add_flag("--json", as_json, "Print the report as JSON");
    app->add_flag("--ghosts", ghosts,
                  "Also validate every two-reflection ghost's system against the exact kernel following its path");
    app->add_option("--max-rms-um", max_rms, "Fail (exit 1) when the RMS position error exceeds this");
    app->add_option("--max-rms-80-um", max_rms_80, "Fail when the RMS error over 0-80 % of the field exceeds this");
    app->add_option("--max-p99-um", max_p99, "Fail when the 99th percentile position error exceeds this");
    app->add_option("--max-error-um", max_error, "Fail when the largest position error exceeds this");
    app->add_option("--min-vignetting-agreement", min_agreement, "Fail when fewer rays than this fraction agree");
  }
  int run() override {
    const Lens lens = load_lens(lens_path);
    OpenCLContext context(device);
    ValidateOptions vo;
    vo.compile = flags.options();
    vo.rays = rays;
    vo.double_precision = double_precision;
    const ValidationReport r = validate_lens(lens, vo, context);
    const Accuracy& a = r.accuracy;
    // Each ghost: its unfolded lens compiled and checked like the lens itself.
    std::vector<GhostValidation> ghost_reports;
    if (ghosts) {
      if (vo.compile.reverse) throw Error("--ghosts", "ghosts are validated object -> image only, not with --reverse");
      ghost_reports = validate_ghosts(lens, vo, context);
    }
    if (as_json) {
      json j = validation_json(r);
      j["stop_surface"] = aperture_stop(lens);
      if (ghosts) {
        json list = json::array();
        for (const auto& [path, report] : ghost_reports) {
          json g = validation_json(report);
          g["surfaces"] = {path.first, path.second};
          list.push_back(g);
        }
        j["ghosts"] = list;
      }
      std::cout << j.dump(2) << "\n";
    } else {
      fmt::print("{}: {} of degree {}, {} variables, {} kernel on {}\n", r.lens, r.fitted ? "fit" : "Taylor expansion",
                 r.degree, r.num_vars, r.double_precision ? "double" : "float", r.device);
      fmt::print("  rays {}: exact passes {}, polynomial passes {}, vignetting agreement {:.2f} %\n", a.rays,
                 a.valid_reference, a.valid_test, 100 * a.vignetting_agreement);
      if (r.dropped_field_points > 0) {
        std::vector<int> percent;
        for (double f : r.dropped_fields) percent.push_back(static_cast<int>(std::lround(100 * f)));
        std::sort(percent.begin(), percent.end());
        percent.erase(std::unique(percent.begin(), percent.end()), percent.end());
        fmt::print(
            "  not compared: {} of {} field points, at {} % of the field, outside the image the lens forms (no "
            "chief ray through the stop centre reaches them)\n",
            r.dropped_field_points, r.field_points, fmt::join(percent, ", "));
      }
      if (r.dropped_pupil_rays > 0)
        fmt::print("  not compared: {} of {} pupil rays that cannot be aimed from their chief ray\n",
                   r.dropped_pupil_rays, r.pupil_rays);
      fmt::print("  {:<10}{:>8}{:>12}{:>12}{:>12}{:>14}{:>12}\n", "field", "rays", "rms um", "p99 um", "max um",
                 "rms dir", "max dT");
      auto row = [](const char* label, const ZoneErrors& z) {
        fmt::print("  {:<10}{:>8}{:>12.4g}{:>12.4g}{:>12.4g}{:>14.3g}{:>12.3g}\n", label, z.rays, z.rms_position_um,
                   z.p99_position_um, z.max_position_um, z.rms_direction, z.max_transmittance);
      };
      row("all", a.all);
      row("0-50 %", a.zones[0]);
      row("50-80 %", a.zones[1]);
      row("80-100 %", a.zones[2]);
      row("0-80 %", a.inner);
      if (std::isfinite(r.float_vs_double_max_um))
        fmt::print("  float kernel vs double kernel: at most {:.3g} um apart\n", r.float_vs_double_max_um);
      if (ghosts) {
        fmt::print("  ghosts ({}): rays that pass both, RMS and max position error, max dT\n", ghost_reports.size());
        for (const auto& [path, report] : ghost_reports) {
          const Accuracy& g = report.accuracy;
          fmt::print("    [{}, {}]: {:>7} rays, RMS {:.4g} um, max {:.4g} um, max dT {:.3g}\n", path.first, path.second,
                     g.both_valid, g.all.rms_position_um, g.all.max_position_um, g.all.max_transmittance);
        }
      }
    }
    std::vector<std::string> failures;
    auto check = [&](double limit, double value, const char* what) {
      if (!std::isnan(limit) && !(value <= limit))
        failures.push_back(fmt::format("{} {:.4g} exceeds {:.4g}", what, value, limit));
    };
    check(max_rms, a.all.rms_position_um, "RMS position error (um)");
    check(max_rms_80, a.inner.rms_position_um, "RMS position error over 0-80 % of the field (um)");
    check(max_p99, a.all.p99_position_um, "p99 position error (um)");
    check(max_error, a.all.max_position_um, "largest position error (um)");
    if (!std::isnan(min_agreement) && !(a.vignetting_agreement >= min_agreement))
      failures.push_back(
          fmt::format("vignetting agreement {:.4f} is below {:.4f}", a.vignetting_agreement, min_agreement));
    if (a.both_valid == 0) failures.push_back("no ray passes both the exact and the polynomial kernel");
    if (!failures.empty()) {
      for (const auto& f : failures) fmt::print(stderr, "polyopt: error: {}: {}\n", lens_path, f);
      return 1;
    }
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_validate_command() { return std::make_unique<ValidateCommand>(); }

}  // namespace polyopt::cli
