#include "cli/common.h"

#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>

#include "compile/evaluator.h"

namespace polyopt::cli {

std::string stem_of(const std::string& path) { return std::filesystem::path(path).stem().string(); }

bool looks_like_blob(const std::string& path) {
  if (std::filesystem::path(path).extension() == ".poly") return true;
  std::ifstream in(path, std::ios::binary);
  char magic[7] = {};
  in.read(magic, 7);
  return in.gcount() == 7 && std::string(magic, 7) == "POLYOPT";
}

void CompileFlags::add(CLI::App* app, bool all) {
  app->add_option("--degree", degree, "Truncation degree, 1 to 15 (default 5)");
  app->add_option("--wavelength", wavelength, "Design wavelength lambda0 in nm (default: the prescription's)");
  app->add_flag("--fit", fit, "Fit the polynomials to exactly traced rays instead of expanding about the axis");
  app->add_option("--max-terms", max_terms, "With --fit: basis functions per output, chosen greedily (default all)")
      ->check(CLI::Range(0, 100000));
  app->add_option("--train-rays", train_rays, "With --fit: rays that pass the lens to train on (default 20000)")
      ->check(CLI::Range(1, 10000000));
  app->add_option("--seed", seed, "With --fit: random seed of the training rays (default 1)");
  app->add_option("--fit-variables", fit_variables,
                  "With --fit: 'pupil-angle' (default: entrance-pupil position and angle, docs/fitting.md) or 'ray'")
      ->check(CLI::IsMember({"pupil-angle", "ray"}));
  app->add_option("--fit-pupil-mm", fit_pupil_mm,
                  "With --fit: the plane of the pupil variable, mm after the first vertex (default: where the real "
                  "chief rays cross nearest the axis)");
  app->add_option("--fit-rim-stretch", fit_rim_stretch,
                  "With --fit: stretch the pupil variable toward the rim of its domain by B, 0 (none) to below 1, or "
                  "'auto' (default: 0.4 where it fits the training rays clearly better, else none; docs/fitting.md)");
  if (!all) return;
  app->add_flag("--spectral", spectral, "Wavelength as fifth variable (expanded in lambda - lambda0)");
  app->add_flag("--reverse", reverse, "Image -> object (rays start on the sensor)");
  app->add_flag("--lambert", lambert, "Multiply the transmittance by the cosine at the image plane");
  app->add_option("--focus", focus, "'auto': put the image plane at the paraxial focus")
      ->check(CLI::IsMember({"auto"}));
  app->add_flag("--prune-apertures", prune_apertures,
                "Keep only the apertures that ever block a ray of the field first");
  app->add_option("--aperture-degree", aperture_degree, "Degree of the aperture polynomials (default: --degree)");
  app->add_option("--prune-um", prune_um, "Drop terms contributing less than this (um) over the standard rays");
}

namespace {

/// --fit-rim-stretch: 'auto' (NaN) or a number; the fit checks the number's range.
double parse_rim_stretch(const std::string& text) {
  if (text == "auto") return NAN;
  std::size_t used = 0;
  double b = NAN;
  try {
    b = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || std::isnan(b))
    throw Error("--fit-rim-stretch", fmt::format("expected a number in [0, 1) or 'auto', got '{}'", text));
  return b;
}

}  // namespace

CompileOptions CompileFlags::options() const {
  CompileOptions o;
  o.degree = degree;
  o.spectral = spectral;
  o.reverse = reverse;
  o.lambert = lambert;
  o.wavelength_nm = wavelength;
  o.focus_auto = focus == "auto";
  o.prune_apertures = prune_apertures;
  o.aperture_degree = aperture_degree;
  o.prune_um = prune_um;
  o.fit = fit;
  o.max_terms = max_terms;
  o.train_rays = train_rays;
  o.seed = seed;
  o.fit_variables = fit_variables == "ray" ? FitVariables::ray : FitVariables::pupil_angle;
  o.fit_pupil_mm = fit_pupil_mm;
  o.fit_rim_stretch = parse_rim_stretch(fit_rim_stretch);
  return o;
}

Accuracy standard_accuracy(const Lens& lens, const CompiledLens& c, int rays) {
  return cpu_accuracy(lens, c, standard_rays(lens, ray_set_options_for(c, rays)));
}

json accuracy_json(const Accuracy& a) {
  auto zone = [](const ZoneErrors& z) {
    return json{{"rays", z.rays},
                {"rms_position_error_um", z.rms_position_um},
                {"p99_position_error_um", z.p99_position_um},
                {"max_position_error_um", z.max_position_um},
                {"rms_direction_error", z.rms_direction},
                {"max_transmittance_error", z.max_transmittance}};
  };
  json j{{"rays", a.rays},
         {"valid_exact", a.valid_reference},
         {"valid_poly", a.valid_test},
         {"vignetting_agreement", a.vignetting_agreement}};
  const json all = zone(a.all);
  for (const auto& item : all.items())
    if (item.key() != "rays") j[item.key()] = item.value();
  j["field_0_80"] = zone(a.inner);
  j["zones"] = json{{"0-50%", zone(a.zones[0])}, {"50-80%", zone(a.zones[1])}, {"80-100%", zone(a.zones[2])}};
  return j;
}

json paraxial_json(const ParaxialData& p) {
  return json{{"efl_x_mm", finite_or_null(p.x.efl)},
              {"efl_y_mm", finite_or_null(p.y.efl)},
              {"bfl_x_mm", finite_or_null(p.x.bfl)},
              {"bfl_y_mm", finite_or_null(p.y.bfl)},
              {"image_distance_x_mm", finite_or_null(p.x.image_distance)},
              {"image_distance_y_mm", finite_or_null(p.y.image_distance)},
              {"magnification_x", finite_or_null(p.x.magnification)},
              {"magnification_y", finite_or_null(p.y.magnification)},
              {"front_principal_x_mm", finite_or_null(p.x.front_principal)},
              {"front_principal_y_mm", finite_or_null(p.y.front_principal)},
              {"back_principal_x_mm", finite_or_null(p.x.back_principal)},
              {"back_principal_y_mm", finite_or_null(p.y.back_principal)},
              {"f_number", finite_or_null(p.y.f_number)},
              {"entrance_pupil_mm", finite_or_null(p.y.entrance_pupil)},
              {"entrance_pupil_semi_diameter_mm", finite_or_null(p.y.entrance_pupil_semi_diameter)}};
}

}  // namespace polyopt::cli
