// polyopt compile: a lens into NAME.poly and the generated code of each --target (NAME.cl,
// NAME.cuh, NAME.h and NAME.c), with its accuracy summary; with --ghosts, its ghosts in both.
#include <fmt/format.h>

#include <cmath>
#include <iostream>
#include <utility>
#include <vector>

#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "base/atomic_file.h"
#include "compile/compiler.h"
#include "compile/prescription.h"
#include "emit/blob.h"
#include "emit/emitter.h"

namespace polyopt::cli {
namespace {

struct CompileCommand final : Command {
  std::string lens_path, out_dir = ".";
  CompileFlags flags;
  double target_um = 0;
  bool as_json = false, ghosts = false;
  int max_ghosts = 0;
  double min_intensity = 0;
  std::string targets = "opencl";
  void setup(CLI::App* app) override {
    app->add_option("LENS.json", lens_path, "Lens prescription")->required();
    app->add_option("-o,--output", out_dir, "Directory for NAME.poly and the generated code (default .)");
    app->add_option("--target", targets,
                    "Generated code: opencl (NAME.cl), cuda (NAME.cuh), c (NAME.h and NAME.c), a comma-separated "
                    "list, or all (default opencl; NAME.poly is always written)");
    flags.add(app);
    app->add_option("--target-um", target_um,
                    "Pick the cheapest system (Taylor or fit, lowest degree) whose RMS error over 0-80 % of the "
                    "field is at most this")
        ->check(CLI::PositiveNumber);
    app->add_flag("--json", as_json, "Print the summary as JSON");
    app->add_flag("--ghosts", ghosts,
                  "Also compile every two-reflection ghost (reflect at surface j, then at i < j) as its own system, "
                  "stored in NAME.poly and emitted as PREFIX_ghost_trace");
    app->add_option("--max-ghosts", max_ghosts, "With --ghosts: keep only this many of the brightest (default all)")
        ->check(CLI::NonNegativeNumber);
    app->add_option("--min-intensity", min_intensity,
                    "With --ghosts: skip the ghosts whose axis-ray transmittance is below this (default 0)")
        ->check(CLI::NonNegativeNumber);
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

  int run() override {
    const std::vector<Target> chosen = parse_targets(targets, "--target");
    const Lens lens = load_lens(lens_path);
    Accuracy a;
    CompiledLens c;
    if (target_um > 0) {
      c = cheapest(lens, a);
    } else {
      c = compile_lens(lens, flags.options());
      a = standard_accuracy(lens, c, 2000);
    }
    if (!ghosts && (max_ghosts > 0 || min_intensity > 0))
      throw Error(max_ghosts > 0 ? "--max-ghosts" : "--min-intensity", "needs --ghosts");
    // The ghosts as the main system was made (--target-um may have chosen its degree and method).
    CompileOptions ghost_options = flags.options();
    ghost_options.degree = c.degree;
    ghost_options.fit = c.domain.fitted;
    if (ghosts) c.ghosts = compile_ghosts(lens, ghost_options, min_intensity, max_ghosts);
    const std::vector<CompiledGhost>& ghost_systems = c.ghosts;
    const std::string name = stem_of(lens_path);
    // Everything is generated before anything is written, so a failure leaves no file behind.
    std::vector<std::pair<std::string, std::string>> files;
    auto generate = [&](const CompiledLens& system, const std::string& stem) {
      files.emplace_back(out_dir + "/" + stem + ".poly", write_blob(system));
      EmitOptions eo;
      eo.c_header_name = stem + ".h";
      for (Target t : chosen)
        for (const EmittedFile& f : emit_target(system, t, eo))
          files.emplace_back(out_dir + "/" + stem + f.extension, f.text);
    };
    generate(c, name);
    std::vector<std::string> written;
    for (const auto& [path, text] : files) {
      write_file_atomically(path, text);
      written.push_back(path);
    }
    const char* names[4] = {"x", "y", "dx", "dy"};
    const char* method = c.domain.fitted ? "fit" : "taylor";
    if (as_json) {
      json terms;
      for (int k = 0; k < 4; ++k) terms[names[k]] = c.main[k].num_terms();
      terms["transmittance"] = c.modulation.num_terms();
      terms["apertures"] = aperture_terms(c);
      terms["total"] = total_terms(c);
      json j{{"lens", lens.name},
             {"method", method},
             {"degree", c.degree},
             {"variables", c.num_vars},
             {"wavelength_nm", c.wavelength_nm},
             {"reverse", c.reverse},
             {"image_distance_mm", c.image_distance_mm},
             {"terms", terms},
             {"apertures", c.apertures.size()},
             {"paraxial", paraxial_json(c.paraxial)},
             {"stop_surface", aperture_stop(lens)},
             {"compile_ms", 1000 * c.compile_seconds}};
      // The training error (on the rays fitted to) and the test error (on the standard rays,
      // which a fit never sees), kept apart: only the second says how good the system is.
      j["train_rms_um"] = finite_or_null(c.fit.train_rms_um);
      j["test_rms_um"] = json{{"0-80%", a.inner.rms_position_um}, {"80-100%", a.zones[2].rms_position_um}};
      if (c.domain.fitted) {
        j["fit_ms"] = 1000 * c.fit.seconds;
        j["train_rays"] = c.fit.train_rays;
        j["traced_rays"] = c.fit.traced_rays;
        j["symmetric_form"] = c.fit.symmetric;
        j["rim_stretch"] = c.input.rim_stretch;  // 0: none
        json lo = json::array(), hi = json::array();
        for (int v = 0; v < c.num_vars; ++v) {
          lo.push_back(c.domain.lo[v]);
          hi.push_back(c.domain.hi[v]);
        }
        j["domain"] = json{{"lo", lo}, {"hi", hi}};
      }
      j["accuracy"] = accuracy_json(a);
      if (ghosts) {
        json list = json::array();
        for (std::size_t k = 0; k < ghost_systems.size(); ++k) {
          const CompiledGhost& g = ghost_systems[k];
          list.push_back(json{{"ghost", k},
                              {"surfaces", {g.path.first, g.path.second}},
                              {"terms", total_terms(g.system)},
                              {"intensity", g.intensity}});
        }
        j["ghosts"] = list;
      }
      j["outputs"] = written;
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    const auto& p = c.paraxial;
    fmt::print("{}: {} of degree {}, {} variables{}, lambda0 {} nm\n", lens.name,
               c.domain.fitted ? "fit" : "Taylor expansion", c.degree, c.num_vars, c.reverse ? ", image -> object" : "",
               c.wavelength_nm);
    fmt::print("  terms: x {}, y {}, dx {}, dy {}, transmittance {}; {} apertures\n", c.main[0].num_terms(),
               c.main[1].num_terms(), c.main[2].num_terms(), c.main[3].num_terms(), c.modulation.num_terms(),
               c.apertures.size());
    fmt::print("  focus: EFL {:.4f} mm, BFL {:.4f} mm, image plane {:.4f} mm after the last vertex, f/{:.2f}\n",
               p.y.efl, p.y.bfl, c.image_distance_mm, p.y.f_number);
    if (std::abs(p.x.efl - p.y.efl) > 1e-9 * std::abs(p.y.efl))
      fmt::print("  x section: EFL {:.4f} mm, BFL {:.4f} mm\n", p.x.efl, p.x.bfl);
    if (c.domain.fitted)
      fmt::print("  fit: {} training rays that pass ({} traced){}{}, training RMS {:.3g} um, in {:.0f} ms\n",
                 c.fit.train_rays, c.fit.traced_rays, c.fit.symmetric ? ", in the symmetric form" : "",
                 c.input.stretched() ? fmt::format(", pupil stretched toward its rim by {}", c.input.rim_stretch) : "",
                 c.fit.train_rms_um, 1000 * c.fit.seconds);
    fmt::print(
        "  accuracy vs exact tracer ({} rays, {} pass both): RMS {:.3g} um, p99 {:.3g} um, max {:.3g} um "
        "(0-80 % field: RMS {:.3g} um; 80-100 %: {:.3g} um); vignetting agreement {:.2f} %\n",
        a.rays, a.both_valid, a.all.rms_position_um, a.all.p99_position_um, a.all.max_position_um,
        a.inner.rms_position_um, a.zones[2].rms_position_um, 100 * a.vignetting_agreement);
    if (ghosts) {
      fmt::print("  ghosts: {} compiled (reflect at j, then at i), in the blob and the code as ghost 0..{}\n",
                 ghost_systems.size(), static_cast<long>(ghost_systems.size()) - 1);
      for (std::size_t k = 0; k < ghost_systems.size(); ++k) {
        const CompiledGhost& g = ghost_systems[k];
        fmt::print("    ghost {} [{}, {}]: intensity {:.3g} on axis, {} terms\n", k, g.path.first, g.path.second,
                   g.intensity, total_terms(g.system));
      }
    }
    std::string list;
    for (std::size_t k = 0; k < written.size(); ++k)
      list += (k == 0 ? "" : k + 1 == written.size() ? " and " : ", ") + written[k];
    fmt::print("  compiled in {:.2f} ms; wrote {}\n", 1000 * c.compile_seconds, list);
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_compile_command() { return std::make_unique<CompileCommand>(); }

}  // namespace polyopt::cli
