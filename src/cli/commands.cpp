#include "cli/commands.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/suggest.h"
#include "compile/compiler.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "compile/ray_csv.h"
#include "compile/ray_set.h"
#include "device/exact_device.h"
#include "device/opencl_host.h"
#include "device/validate.h"
#include "emit/blob.h"
#include "emit/opencl_emitter.h"
#include "optics/material.h"
#include "poly/format.h"

namespace polyopt::cli {
namespace {

using json = nlohmann::ordered_json;

// --- Shared helpers ------------------------------------------------------------------------

std::string stem_of(const std::string& path) {
  std::string name = path.substr(path.find_last_of('/') + 1);
  const auto dot = name.find_last_of('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

/// A blob by its magic, or by its name: a NAME.poly that is not a blob is reported as such
/// ("not a polyopt blob") rather than as invalid JSON.
bool looks_like_blob(const std::string& path) {
  if (path.size() >= 5 && path.compare(path.size() - 5, 5, ".poly") == 0) return true;
  std::ifstream in(path, std::ios::binary);
  char magic[7] = {};
  in.read(magic, 7);
  return in.gcount() == 7 && std::string(magic, 7) == "POLYOPT";
}

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

/// Options shared by the subcommands that compile.
struct CompileFlags {
  int degree = 5;
  bool spectral = false, reverse = false, lambert = false;
  double wavelength = NAN;
  std::string focus;
  bool prune_apertures = false;
  int aperture_degree = 0;
  double prune_um = 0;
  bool fit = false;
  int max_terms = 0, train_rays = 20000;
  std::uint64_t seed = 1;
  void add(CLI::App* app, bool all = true) {
    app->add_option("--degree", degree, "Truncation degree, 1 to 15 (default 5)");
    app->add_option("--wavelength", wavelength, "Design wavelength lambda0 in nm (default: the prescription's)");
    app->add_flag("--fit", fit, "Fit the polynomials to exactly traced rays instead of expanding about the axis");
    app->add_option("--max-terms", max_terms, "With --fit: basis functions per output, chosen greedily (default all)")
        ->check(CLI::Range(0, 100000));
    app->add_option("--train-rays", train_rays, "With --fit: rays that pass the lens to train on (default 20000)")
        ->check(CLI::Range(1, 10000000));
    app->add_option("--seed", seed, "With --fit: random seed of the training rays (default 1)");
    if (!all) return;
    app->add_flag("--spectral", spectral, "Wavelength as fifth variable (expanded in lambda - lambda0)");
    app->add_flag("--reverse", reverse, "Image -> object (rays start on the sensor)");
    app->add_flag("--lambert", lambert, "Multiply the transmittance by the cosine at the image plane");
    app->add_option("--focus", focus, "'auto': put the image plane at the paraxial focus")->check(CLI::IsMember({"auto"}));
    app->add_flag("--prune-apertures", prune_apertures,
                  "Keep only the apertures that ever block a ray of the field first");
    app->add_option("--aperture-degree", aperture_degree, "Degree of the aperture polynomials (default: --degree)");
    app->add_option("--prune-um", prune_um, "Drop terms contributing less than this (um) over the standard rays");
  }
  CompileOptions options() const {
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
    return o;
  }
};

/// CPU accuracy of the compiled polynomials against the exact tracer over the standard rays.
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
  json j{{"rays", a.rays}, {"valid_exact", a.valid_reference}, {"valid_poly", a.valid_test},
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

// --- compile -------------------------------------------------------------------------------

struct CompileCommand {
  std::string lens_path, out_dir = ".";
  CompileFlags flags;
  double target_um = 0;
  bool as_json = false;
  void setup(CLI::App* app) {
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    app->add_option("-o,--output", out_dir, "Directory for NAME.poly and NAME.cl (default .)");
    flags.add(app);
    app->add_option("--target-um", target_um,
                    "Pick the cheapest system (Taylor or fit, lowest degree) whose RMS error over 0-80 % of the "
                    "field is at most this")
        ->check(CLI::PositiveNumber);
    app->add_flag("--json", as_json, "Print the summary as JSON");
  }

  /// The cheapest system that meets --target-um: degree by degree, Taylor (unless --fit) before a
  /// fit of the same degree, judged on the standard rays (independent of a fit's training rays).
  CompiledLens cheapest(const Lens& lens, Accuracy& accuracy) const {
    std::string best;
    double best_um = INFINITY;
    for (int degree = 1; degree <= kMaxDegree; degree += 2)
      for (bool fit : {false, true}) {
        if (flags.fit && !fit) continue;
        CompileOptions o = flags.options();
        o.degree = degree;
        o.fit = fit;
        CompiledLens c;
        try {
          c = compile_lens(lens, o);
        } catch (const Error&) {
          continue;  // too few rays for this degree's unknowns, or too much memory: try the next
        }
        accuracy = standard_accuracy(lens, c, 2000);
        const double um = accuracy.inner.rms_position_um;
        if (um <= target_um) return c;
        if (um < best_um) {
          best_um = um;
          best = fmt::format("{} of degree {} with {:.3g} um", fit ? "a fit" : "the Taylor expansion", degree, um);
        }
      }
    throw Error("--target-um", fmt::format("no system reaches {} um RMS over 0-80 % of the field; the best was {}",
                                           target_um, best.empty() ? "none" : best));
  }

  int run() {
    const Lens lens = load_lens(lens_path);
    Accuracy a;
    CompiledLens c;
    if (target_um > 0) {
      c = cheapest(lens, a);
    } else {
      c = compile_lens(lens, flags.options());
      a = standard_accuracy(lens, c, 2000);
    }
    const std::string name = stem_of(lens_path);
    const std::string blob_path = out_dir + "/" + name + ".poly", cl_path = out_dir + "/" + name + ".cl";
    const std::string blob = write_blob(c);
    const std::string cl = emit_opencl(c);
    write_file_atomically(blob_path, blob);
    write_file_atomically(cl_path, cl);
    const char* names[4] = {"x", "y", "dx", "dy"};
    const char* method = c.domain.fitted ? "fit" : "taylor";
    if (as_json) {
      json terms;
      for (int k = 0; k < 4; ++k) terms[names[k]] = c.main[k].num_terms();
      terms["transmittance"] = c.modulation.num_terms();
      terms["apertures"] = aperture_terms(c);
      terms["total"] = total_terms(c);
      json j{{"lens", lens.name}, {"method", method}, {"degree", c.degree}, {"variables", c.num_vars},
             {"wavelength_nm", c.wavelength_nm}, {"reverse", c.reverse},
             {"image_distance_mm", c.image_distance_mm}, {"terms", terms}, {"apertures", c.apertures.size()},
             {"paraxial", paraxial_json(c.paraxial)}, {"compile_ms", 1000 * c.compile_seconds}};
      // The training error (on the rays fitted to) and the test error (on the standard rays,
      // which a fit never sees), kept apart: only the second says how good the system is.
      j["train_rms_um"] = finite_or_null(c.fit.train_rms_um);
      j["test_rms_um"] = json{{"0-80%", a.inner.rms_position_um}, {"80-100%", a.zones[2].rms_position_um}};
      if (c.domain.fitted) {
        j["fit_ms"] = 1000 * c.fit.seconds;
        j["train_rays"] = c.fit.train_rays;
        j["traced_rays"] = c.fit.traced_rays;
        j["symmetric_form"] = c.fit.symmetric;
        json lo = json::array(), hi = json::array();
        for (int v = 0; v < c.num_vars; ++v) {
          lo.push_back(c.domain.lo[v]);
          hi.push_back(c.domain.hi[v]);
        }
        j["domain"] = json{{"lo", lo}, {"hi", hi}};
      }
      j["accuracy"] = accuracy_json(a);
      j["outputs"] = {blob_path, cl_path};
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    const auto& p = c.paraxial;
    fmt::print("{}: {} of degree {}, {} variables{}, lambda0 {} nm\n", lens.name,
               c.domain.fitted ? "fit" : "Taylor expansion", c.degree, c.num_vars,
               c.reverse ? ", image -> object" : "", c.wavelength_nm);
    fmt::print("  terms: x {}, y {}, dx {}, dy {}, transmittance {}; {} apertures\n", c.main[0].num_terms(),
               c.main[1].num_terms(), c.main[2].num_terms(), c.main[3].num_terms(), c.modulation.num_terms(),
               c.apertures.size());
    fmt::print("  focus: EFL {:.4f} mm, BFL {:.4f} mm, image plane {:.4f} mm after the last vertex, f/{:.2f}\n",
               p.y.efl, p.y.bfl, c.image_distance_mm, p.y.f_number);
    if (std::abs(p.x.efl - p.y.efl) > 1e-9 * std::abs(p.y.efl))
      fmt::print("  x section: EFL {:.4f} mm, BFL {:.4f} mm\n", p.x.efl, p.x.bfl);
    if (c.domain.fitted)
      fmt::print("  fit: {} training rays that pass ({} traced){}, training RMS {:.3g} um, in {:.0f} ms\n",
                 c.fit.train_rays, c.fit.traced_rays, c.fit.symmetric ? ", in the symmetric form" : "",
                 c.fit.train_rms_um, 1000 * c.fit.seconds);
    fmt::print("  accuracy vs exact tracer ({} rays, {} pass both): RMS {:.3g} um, p99 {:.3g} um, max {:.3g} um "
               "(0-80 % field: RMS {:.3g} um; 80-100 %: {:.3g} um); vignetting agreement {:.2f} %\n",
               a.rays, a.both_valid, a.all.rms_position_um, a.all.p99_position_um, a.all.max_position_um,
               a.inner.rms_position_um, a.zones[2].rms_position_um, 100 * a.vignetting_agreement);
    fmt::print("  compiled in {:.2f} ms; wrote {} and {}\n", 1000 * c.compile_seconds, blob_path, cl_path);
    return 0;
  }
};

// --- focus ---------------------------------------------------------------------------------

struct FocusCommand {
  std::string lens_path, object_distance;
  double wavelength = NAN;
  bool as_json = false;
  void setup(CLI::App* app) {
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    app->add_option("--wavelength", wavelength, "Wavelength in nm (default: the prescription's)");
    app->add_option("--object-distance", object_distance, "Object to first vertex in mm, or 'infinity'");
    app->add_flag("--json", as_json, "Print JSON");
  }
  int run() {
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
    return 0;
  }
};

// --- eval ----------------------------------------------------------------------------------

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void on_interrupt(int) {
  g_interrupted = 1;
  remove_pending_outputs();
  std::_Exit(130);
}

struct EvalCommand {
  std::string input, rays_path, out_path;
  bool exact = false;
  CompileFlags flags;
  void setup(CLI::App* app) {
    app->add_option("LENS", input, "LENS.json (compiled on the fly) or NAME.poly")->required();
    app->add_option("RAYS.csv", rays_path, "Rays: header x,y,dx,dy[,lambda_nm]")->required();
    app->add_option("-o,--output", out_path, "Output CSV (default: standard output)");
    app->add_flag("--exact", exact, "Use the exact tracer instead of the polynomials");
    flags.add(app, false);
  }
  int run() {
    Lens lens;
    CompiledLens compiled;
    double lambda0 = 550;
    if (looks_like_blob(input)) {
      if (exact) throw Error(input, "--exact needs the prescription (LENS.json), not a compiled blob");
      compiled = load_blob(input);
      lambda0 = compiled.wavelength_nm;
    } else {
      lens = load_lens(input);
      lambda0 = std::isnan(flags.wavelength) ? lens.wavelength_nm : flags.wavelength;
      if (!exact) compiled = compile_lens(lens, flags.options());
    }
    std::unique_ptr<BatchEvaluator> evaluator;
    if (!exact) evaluator = std::make_unique<BatchEvaluator>(compiled);
    std::ifstream file(rays_path);
    if (!file) throw Error(rays_path, std::string("cannot open: ") + std::strerror(errno));
    RayCsvReader reader(file, rays_path, lambda0);
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
    std::unique_ptr<AtomicOutput> output;
    if (!out_path.empty()) output = std::make_unique<AtomicOutput>(out_path);
    std::ostream& out = output ? output->stream() : std::cout;
    write_result_header(out);
    // Rays go through in blocks: memory stays bounded whatever the file's size, and the
    // polynomials are evaluated a block at a time by the vectorised evaluator.
    constexpr std::size_t kBlock = 4096;
    std::vector<RayIn> block;
    std::vector<TraceResult> results(kBlock);
    auto flush = [&] {
      if (exact)
        for (std::size_t i = 0; i < block.size(); ++i) results[i] = trace_exact(lens, block[i]);
      else
        evaluator->evaluate(block.data(), block.size(), results.data());
      for (std::size_t i = 0; i < block.size(); ++i) write_result_row(out, results[i]);
      block.clear();
    };
    // The wavelengths where every glass of the prescription has a valid dispersion formula: a ray
    // outside them is an error, not an extrapolated index.
    double lambda_min = 0, lambda_max = INFINITY;
    for (const Surface& surface : lens.surfaces) {
      lambda_min = std::max(lambda_min, surface.material.min_lambda_nm());
      lambda_max = std::min(lambda_max, surface.material.max_lambda_nm());
    }
    RayIn ray;
    std::size_t rays = 0, outside = 0;
    while (reader.next(ray)) {
      if (reader.has_wavelength() && !(ray.lambda_nm >= lambda_min && ray.lambda_nm <= lambda_max))
        throw Error(rays_path + ":" + std::to_string(reader.line()),
                    fmt::format("lambda_nm {} is outside the range where the lens's glasses are defined ({:g} to {:g} nm)",
                                ray.lambda_nm, lambda_min, lambda_max));
      if (!exact && compiled.num_vars == 4 && reader.has_wavelength() && ray.lambda_nm != compiled.wavelength_nm)
        throw Error(rays_path + ":" + std::to_string(reader.line()),
                    fmt::format("rays at {} nm, but the polynomials are for {} nm only (compile with --spectral)",
                                ray.lambda_nm, compiled.wavelength_nm));
      const double v[5] = {ray.x, ray.y, ray.dx, ray.dy, ray.lambda_nm - compiled.wavelength_nm};
      outside += !exact && !compiled.domain.contains(v, compiled.num_vars);
      ++rays;
      block.push_back(ray);
      if (block.size() == kBlock) flush();
    }
    flush();
    if (output) output->commit();
    // A fit is evaluated outside its domain too (where a renderer would extrapolate), but says so.
    if (outside > 0)
      fmt::print(stderr, "polyopt: {} of {} rays lie outside the domain the polynomials were fitted on ({})\n",
                 outside, rays, compiled.domain.describe(compiled.num_vars));
    return 0;
  }
};

// --- print ---------------------------------------------------------------------------------

void print_sparse(const char* label, const SparsePoly& p) {
  std::ostringstream os;
  os << p;
  fmt::print("{} = {}\n", label, os.str());
}

struct PrintCommand {
  std::string input;
  CompileFlags flags;
  void setup(CLI::App* app) {
    app->add_option("LENS", input, "LENS.json or NAME.poly")->required();
    flags.add(app);
  }
  int run() {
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
      const std::string label = a.stop ? fmt::format("stop (surface {}, radius {} mm)", a.surface, a.radius)
                                       : fmt::format("rim of surface {} (radius {} mm)", a.surface, a.radius);
      print_sparse((label + ": x").c_str(), a.x);
      print_sparse((label + ": y").c_str(), a.y);
    }
    fmt::print("# {} terms in the ray map, {} in the transmittance, {} apertures\n", total, c.modulation.num_terms(),
               c.apertures.size());
    return 0;
  }
};

// --- glass ---------------------------------------------------------------------------------

struct GlassCommand {
  std::string name;
  double wavelength = 587.5618;
  bool list = false;
  void setup(CLI::App* app) {
    app->add_option("NAME", name, "Glass name, optionally MAKER:NAME");
    app->add_option("--wavelength", wavelength, "Wavelength in nm (default the d line, 587.5618)");
    app->add_flag("--list", list, "List the catalogue");
  }
  int run() {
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
    return 0;
  }
};

// --- validate ------------------------------------------------------------------------------

json validation_json(const ValidationReport& r) {
  json j{{"lens", r.lens}, {"method", r.fitted ? "fit" : "taylor"}, {"degree", r.degree}, {"variables", r.num_vars},
         {"precision", r.double_precision ? "double" : "float"}, {"device", r.device}};
  if (r.fitted) j["train_rms_um"] = finite_or_null(r.train_rms_um);
  const json accuracy = accuracy_json(r.accuracy);
  for (const auto& item : accuracy.items()) j[item.key()] = item.value();
  j["terms"] = r.total_terms;
  j["compile_ms"] = r.compile_ms;
  j["float_vs_double_max_um"] = finite_or_null(r.float_vs_double_max_um);
  return j;
}

struct ValidateCommand {
  std::string lens_path, device;
  CompileFlags flags;
  int rays = 4000;
  bool as_json = false, double_precision = false;
  double max_rms = NAN, max_rms_80 = NAN, max_p99 = NAN, max_error = NAN, min_agreement = NAN;
  void setup(CLI::App* app) {
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    flags.add(app);
    app->add_option("--rays", rays, "Approximate number of rays in the standard set (default 4000)");
    app->add_option("--device", device, "OpenCL device: P:D, or part of its name (default: PoCL's CPU)");
    app->add_flag("--double", double_precision, "Run the polynomial kernel in double (default float)");
    app->add_flag("--json", as_json, "Print the report as JSON");
    app->add_option("--max-rms-um", max_rms, "Fail (exit 1) when the RMS position error exceeds this");
    app->add_option("--max-rms-80-um", max_rms_80, "Fail when the RMS error over 0-80 % of the field exceeds this");
    app->add_option("--max-p99-um", max_p99, "Fail when the 99th percentile position error exceeds this");
    app->add_option("--max-error-um", max_error, "Fail when the largest position error exceeds this");
    app->add_option("--min-vignetting-agreement", min_agreement, "Fail when fewer rays than this fraction agree");
  }
  int run() {
    const Lens lens = load_lens(lens_path);
    if (rays < 1 || rays > 10000000) throw Error("--rays", fmt::format("must be between 1 and 10000000, got {}", rays));
    OpenCLContext context(device);
    ValidateOptions vo;
    vo.compile = flags.options();
    vo.rays = rays;
    vo.double_precision = double_precision;
    const ValidationReport r = validate_lens(lens, vo, context);
    const Accuracy& a = r.accuracy;
    if (as_json) {
      std::cout << validation_json(r).dump(2) << "\n";
    } else {
      fmt::print("{}: {} of degree {}, {} variables, {} kernel on {}\n", r.lens,
                 r.fitted ? "fit" : "Taylor expansion", r.degree, r.num_vars, r.double_precision ? "double" : "float",
                 r.device);
      fmt::print("  rays {}: exact passes {}, polynomial passes {}, vignetting agreement {:.2f} %\n", a.rays,
                 a.valid_reference, a.valid_test, 100 * a.vignetting_agreement);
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
      failures.push_back(fmt::format("vignetting agreement {:.4f} is below {:.4f}", a.vignetting_agreement, min_agreement));
    if (a.both_valid == 0) failures.push_back("no ray passes both the exact and the polynomial kernel");
    if (!failures.empty()) {
      for (const auto& f : failures) fmt::print(stderr, "polyopt: error: {}: {}\n", lens_path, f);
      return 1;
    }
    return 0;
  }
};

// --- bench ---------------------------------------------------------------------------------

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

/// CPU time of this thread (ms): the CPU figures count the time the thread ran, so another
/// process on the machine does not inflate them.
double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

struct BenchCommand {
  std::string lens_path, device;
  CompileFlags flags;
  int rays = 1000000, repeat = 5, max_degree = 11;
  bool as_json = false;
  void setup(CLI::App* app) {
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    flags.add(app);
    app->add_option("--rays", rays, "Rays per throughput run (default 1000000)");
    app->add_option("--repeat", repeat, "Repetitions; the median is reported (default 5)");
    app->add_option("--max-degree", max_degree, "Highest degree of the compile-time table (default 11)");
    app->add_option("--device", device, "OpenCL device: P:D, or part of its name (default: PoCL's CPU)");
    app->add_flag("--json", as_json, "Print JSON");
  }
  int run() {
    using clock = std::chrono::steady_clock;
    const Lens lens = load_lens(lens_path);
    if (rays < 1 || rays > 100000000) throw Error("--rays", fmt::format("must be between 1 and 100000000, got {}", rays));
    if (repeat < 1 || repeat > 1000) throw Error("--repeat", fmt::format("must be between 1 and 1000, got {}", repeat));
    if (max_degree < 3 || max_degree > kMaxDegree)
      throw Error("--max-degree", fmt::format("must be between 3 and {}, got {}", kMaxDegree, max_degree));
    json j{{"lens", lens.name}, {"variables", flags.spectral ? 5 : 4}};
    // Compile time per degree: the median of `repeat` compiles.
    json compile_table = json::array();
    // A fit takes seconds, not milliseconds: it is timed at the chosen degree only.
    const int first_degree = flags.fit ? flags.degree : 3, last_degree = flags.fit ? flags.degree : max_degree;
    double fit_ms = NAN;
    for (int d = first_degree; d <= last_degree; ++d) {
      CompileOptions o = flags.options();
      o.degree = d;
      std::vector<double> ms, fit;
      std::size_t terms = 0;
      for (int r = 0; r < repeat; ++r) {
        const auto t0 = clock::now();
        const CompiledLens c = compile_lens(lens, o);
        ms.push_back(std::chrono::duration<double, std::milli>(clock::now() - t0).count());
        if (c.domain.fitted) fit.push_back(1000 * c.fit.seconds);
        terms = c.modulation.num_terms();
        for (const auto& p : c.main) terms += p.num_terms();
      }
      json row{{"degree", d}, {"compile_ms", median(ms)}, {"terms", terms}, {"peak_rss_mb", peak_rss_mb()}};
      if (!fit.empty()) row["fit_ms"] = fit_ms = median(fit);
      compile_table.push_back(row);
    }
    j["method"] = flags.fit ? "fit" : "taylor";
    j["compile"] = compile_table;
    if (flags.fit) j["fit_ms"] = fit_ms;

    // Throughput at the chosen degree, on the same rays: the standard set, tiled.
    const CompiledLens c = compile_lens(lens, flags.options());
    const RaySet set = standard_rays(lens, ray_set_options_for(c, 4000));
    if (set.rays.empty()) throw Error(lens_path, "no ray of the standard set passes the stop");
    std::vector<RayIn> batch(static_cast<std::size_t>(rays));
    for (std::size_t i = 0; i < batch.size(); ++i) batch[i] = set.rays[i % set.rays.size()];
    const ExactReference reference = exact_reference(lens, c);
    const TraceOptions& to = reference.options;

    OpenCLContext context(device);
    auto device_rate = [&](auto&& run_once) {
      DeviceTimings first;
      run_once(&first);  // warm-up, includes the build
      std::vector<double> kernel_ms, transfer_ms;
      for (int r = 0; r < repeat; ++r) {
        DeviceTimings t;
        run_once(&t);
        kernel_ms.push_back(t.kernel_ms);
        transfer_ms.push_back(t.upload_ms + t.download_ms);
      }
      const double k = median(kernel_ms);
      return json{{"rays_per_second", batch.size() / (k / 1000.0)}, {"kernel_ms", k},
                  {"transfer_ms", median(transfer_ms)}, {"build_ms", first.build_ms}};
    };
    const json exact = device_rate([&](DeviceTimings* t) { trace_exact_device(context, reference.lens, batch, to, false, t); });
    const json exact_float = device_rate([&](DeviceTimings* t) { trace_exact_device(context, reference.lens, batch, to, true, t); });
    const json poly = device_rate([&](DeviceTimings* t) { trace_polynomial_device(context, c, batch, false, t); });
    j["device"] = context.info().to_string();
    j["degree"] = c.degree;
    j["rays"] = batch.size();
    j["exact_kernel_double"] = exact;
    j["exact_kernel_float"] = exact_float;
    j["polynomial_kernel_float"] = poly;
    j["speedup_vs_exact_double"] = poly["rays_per_second"].get<double>() / exact["rays_per_second"].get<double>();
    j["speedup_vs_exact_float"] = poly["rays_per_second"].get<double>() / exact_float["rays_per_second"].get<double>();

    // The library's CPU evaluation, one thread.
    const BatchEvaluator evaluator(c);
    std::vector<TraceResult> out(batch.size());
    evaluator.evaluate(batch.data(), std::min<std::size_t>(batch.size(), 10000), out.data());
    std::vector<double> cpu_ms;
    for (int r = 0; r < repeat; ++r) {
      const double t0 = thread_cpu_ms();
      evaluator.evaluate(batch.data(), batch.size(), out.data());
      cpu_ms.push_back(thread_cpu_ms() - t0);
    }
    const double cpu = median(cpu_ms);
    const std::size_t exact_cpu_rays = std::min<std::size_t>(batch.size(), 200000);
    const double t0 = thread_cpu_ms();
    for (std::size_t i = 0; i < exact_cpu_rays; ++i) out[i] = trace_exact(reference.lens, batch[i], to);
    const double exact_cpu = thread_cpu_ms() - t0;
    j["cpu_evaluate"] = {{"rays_per_second", batch.size() / (cpu / 1000.0)}, {"ms", cpu}, {"threads", 1},
                         {"monomials", evaluator.num_monomials()}};
    j["cpu_exact_tracer"] = {{"rays_per_second", exact_cpu_rays / (exact_cpu / 1000.0)}, {"threads", 1}};
    if (as_json) {
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    fmt::print("{}: {} variables\n", lens.name, c.num_vars);
    fmt::print("  {} time (median of {}):\n", flags.fit ? "fit" : "compile", repeat);
    for (const auto& row : compile_table)
      fmt::print("    degree {:>2}: {:>10.3f} ms, {:>6} terms, peak memory {:.1f} MB\n", row["degree"].get<int>(),
                 row["compile_ms"].get<double>(), row["terms"].get<std::size_t>(), row["peak_rss_mb"].get<double>());
    fmt::print("  throughput at degree {} on {}, {} rays (median of {}; build and transfers apart):\n", c.degree,
               j["device"].get<std::string>(), batch.size(), repeat);
    auto line = [](const char* what, const json& r) {
      fmt::print("    {:<28}{:>10.3g} rays/s  (kernel {:.2f} ms, transfers {:.2f} ms, build {:.0f} ms)\n", what,
                 r["rays_per_second"].get<double>(), r["kernel_ms"].get<double>(), r["transfer_ms"].get<double>(),
                 r["build_ms"].get<double>());
    };
    line("exact tracer kernel, double", exact);
    line("exact tracer kernel, float", exact_float);
    line("polynomial kernel, float", poly);
    fmt::print("    polynomial / exact: {:.2f}x (double exact), {:.2f}x (float exact)\n",
               j["speedup_vs_exact_double"].get<double>(), j["speedup_vs_exact_float"].get<double>());
    fmt::print("  CPU, one thread (per second of its CPU time): evaluate {:.3g} rays/s, exact tracer {:.3g} rays/s\n",
               j["cpu_evaluate"]["rays_per_second"].get<double>(), j["cpu_exact_tracer"]["rays_per_second"].get<double>());
    return 0;
  }
};

// --- devices -------------------------------------------------------------------------------

struct DevicesCommand {
  void setup(CLI::App*) {}
  int run() {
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

int run(int argc, char** argv) {
  CLI::App app{"polyopt: compiles lens prescriptions into polynomial systems and OpenCL C"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "polyopt 0.1.0");

  CompileCommand compile;
  FocusCommand focus;
  EvalCommand eval;
  PrintCommand print;
  GlassCommand glass;
  DevicesCommand devices;
  ValidateCommand validate;
  BenchCommand bench;
  // The subcommands: name, description, its setup and run.
  struct Row {
    const char* name;
    const char* help;
    std::function<void(CLI::App*)> setup;
    std::function<int()> run;
  };
  const Row rows[] = {
      {"compile", "Compile a lens into NAME.poly and NAME.cl", [&](CLI::App* a) { compile.setup(a); }, [&] { return compile.run(); }},
      {"focus", "Paraxial data: focal lengths, image distance, magnification, pupil", [&](CLI::App* a) { focus.setup(a); }, [&] { return focus.run(); }},
      {"eval", "Trace rays from a CSV file through the polynomials or the exact tracer", [&](CLI::App* a) { eval.setup(a); }, [&] { return eval.run(); }},
      {"print", "Print the equations and their statistics", [&](CLI::App* a) { print.setup(a); }, [&] { return print.run(); }},
      {"glass", "Look up a catalogue glass", [&](CLI::App* a) { glass.setup(a); }, [&] { return glass.run(); }},
      {"validate", "Check the generated kernel against the exact tracer kernel on an OpenCL device", [&](CLI::App* a) { validate.setup(a); }, [&] { return validate.run(); }},
      {"bench", "Measure compile time and ray throughput (polynomial vs exact, device and CPU)", [&](CLI::App* a) { bench.setup(a); }, [&] { return bench.run(); }},
      {"devices", "List the OpenCL devices", [&](CLI::App* a) { devices.setup(a); }, [&] { return devices.run(); }},
  };
  std::vector<std::pair<CLI::App*, const Row*>> subs;
  for (const Row& row : rows) {
    CLI::App* sub = app.add_subcommand(row.name, row.help);
    row.setup(sub);
    subs.emplace_back(sub, &row);
  }
  // A first word that is no subcommand gets "did you mean", not CLI11's generic text.
  if (argc > 1 && argv[1][0] != '-') {
    std::vector<std::string> names;
    for (const Row& row : rows) names.push_back(row.name);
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
    for (auto& [sub, row] : subs)
      if (sub->parsed()) return row->run();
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
