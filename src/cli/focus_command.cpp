// polyopt focus: paraxial data of a prescription.
#include <fmt/format.h>

#include <cmath>
#include <cstdlib>
#include <iostream>

#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/prescription.h"
#include "optics/paraxial.h"

namespace polyopt::cli {
namespace {

struct FocusCommand final : Command {
  std::string lens_path, object_distance;
  double wavelength = NAN;
  bool as_json = false;
  void setup(CLI::App* app) override {
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    app->add_option("--wavelength", wavelength, "Wavelength in nm (default: the prescription's)");
    app->add_option("--object-distance", object_distance, "Object to first vertex in mm, or 'infinity'");
    app->add_flag("--json", as_json, "Print JSON");
  }
  int run() override {
    Lens lens = load_lens(lens_path);
    if (!object_distance.empty()) {
      if (object_distance == "infinity") {
        lens.object_at_infinity = true;
      } else {
        char* end = nullptr;
        const double d = std::strtod(object_distance.c_str(), &end);
        if (*end != '\0' || !(d > 0) || !std::isfinite(d))
          throw Error("--object-distance", "must be a distance > 0 in mm or 'infinity', got '" + object_distance + "'");
        lens.object_at_infinity = false;
        lens.object_distance_mm = d;
      }
    }
    const double lambda = std::isnan(wavelength) ? lens.wavelength_nm : wavelength;
    if (!(lambda >= 200 && lambda <= 20000))
      throw Error("--wavelength", fmt::format("must be between 200 and 20000 nm, got {}", lambda));
    const ParaxialData p = paraxial(lens, lambda);
    if (as_json) {
      json j = paraxial_json(p);
      j["lens"] = lens.name;
      j["wavelength_nm"] = lambda;
      j["object_distance_mm"] = lens.object_at_infinity ? json("infinity") : json(lens.object_distance_mm);
      j["stop_surface"] = aperture_stop(lens);
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    fmt::print("{} at {} nm, object at {}\n", lens.name, lambda,
               lens.object_at_infinity ? std::string("infinity") : fmt::format("{} mm", lens.object_distance_mm));
    fmt::print("{:<34}{:>14}{:>14}\n", "", "x section", "y section");
    auto row = [](const char* label, double x, double y) { fmt::print("{:<34}{:>14.4f}{:>14.4f}\n", label, x, y); };
    row("effective focal length (mm)", p.x.efl, p.y.efl);
    row("back focal length (mm)", p.x.bfl, p.y.bfl);
    row("image distance (mm)", p.x.image_distance, p.y.image_distance);
    row("magnification", p.x.magnification, p.y.magnification);
    row("front principal plane (mm)", p.x.front_principal, p.y.front_principal);
    row("back principal plane (mm)", p.x.back_principal, p.y.back_principal);
    row("entrance pupil position (mm)", p.x.entrance_pupil, p.y.entrance_pupil);
    row("entrance pupil semi-diameter (mm)", p.x.entrance_pupil_semi_diameter, p.y.entrance_pupil_semi_diameter);
    row("f-number", p.x.f_number, p.y.f_number);
    const std::size_t stop = aperture_stop(lens);
    fmt::print("aperture stop: surface {}{}\n", stop,
               lens.surfaces[stop].stop ? "" : " (the rim that limits the axial beam; no surface is marked stop)");
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_focus_command() { return std::make_unique<FocusCommand>(); }

}  // namespace polyopt::cli
