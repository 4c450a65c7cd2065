// polyopt sample: aperture sampling of (sensor point, stop point) pairs from a
// CSV file, through the polynomials (Newton on their derivatives) or, with
// --exact, the exact aiming; with --from-object, light tracing of (object point
// or direction, stop point) pairs to the sensor.
#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "base/atomic_file.h"
#include "base/error.h"
#include "cli/command.h"
#include "cli/common.h"
#include "compile/compiler.h"
#include "compile/prescription.h"
#include "compile/sampling.h"

namespace polyopt::cli {
namespace {

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream ss(line);
  std::string f;
  while (std::getline(ss, f, ',')) {
    const auto a = f.find_first_not_of(" \t\r"), b = f.find_last_not_of(" \t\r");
    fields.push_back(a == std::string::npos ? "" : f.substr(a, b - a + 1));
  }
  if (!line.empty() && line.back() == ',') fields.push_back("");
  return fields;
}

struct SampleCommand final : Command {
  std::string input, points_path, out_path;
  bool exact = false;
  double fstop = NAN;
  std::string from_object;
  CompileFlags flags;
  void setup(CLI::App* app) override {
    app->add_option("LENS", input, "LENS.json (compiled on the fly)")->required();
    app->add_option("POINTS.csv", points_path,
                    "Points: header x,y,u,v[,lambda_nm] (sensor point in mm, "
                    "stop point in the unit disc)")
        ->required();
    app->add_option("-o,--output", out_path, "Output CSV (default: standard output)");
    app->add_flag("--exact", exact, "Aim with the exact tracer (the reference) instead of the polynomials");
    app->add_option("--fstop", fstop, "Stop down to this f-number (scales the stop radius; no recompile)");
    app->add_option("--from-object", from_object,
                    "Light tracing: x,y of POINTS are an object point at this distance before the first vertex "
                    "(mm), or with 'infinity' the direction cosines dx,dy of an object at infinity; the output "
                    "adds where the ray lands on the sensor");
    flags.add(app, true);
  }
  int run() override {
    if (looks_like_blob(input))
      throw Error(input,
                  "sample needs the prescription (LENS.json): the "
                  "f-number and the exact reference come from it");
    const Lens lens = load_lens(input);
    const CompiledLens compiled = compile_lens(lens, flags.options());
    const double scale = std::isnan(fstop) ? 1.0 : stop_scale_for_fstop(compiled, fstop, "--fstop");
    // Light tracing: the object distance, 0 for infinity (trace_light's convention).
    const bool light = !from_object.empty();
    double object_distance = 0;
    if (light && from_object != "infinity") {
      char* end = nullptr;
      object_distance = std::strtod(from_object.c_str(), &end);
      if (*end != '\0' || !std::isfinite(object_distance) || !(object_distance > 0))
        throw Error("--from-object", fmt::format("'{}' is not a distance in mm > 0 or 'infinity'", from_object));
    }
    if (light && !exact && compiled.reverse)
      throw Error("--from-object",
                  "light tracing starts on the object side: it needs a forward lens (without "
                  "--reverse), or --exact");
    std::unique_ptr<ApertureSampler> poly;
    std::unique_ptr<ExactApertureSampler> reference;
    if (exact)
      reference = std::make_unique<ExactApertureSampler>(lens, compiled);
    else
      poly = std::make_unique<ApertureSampler>(compiled);

    std::ifstream file(points_path);
    if (!file) throw Error(points_path, std::string("cannot open: ") + std::strerror(errno));
    std::string line;
    long line_number = 1;
    if (!std::getline(file, line))
      throw Error(points_path + ":1", "empty file: expected the header x,y,u,v[,lambda_nm]");
    const auto header = split_fields(line);
    const bool has_lambda = header.size() == 5 && header[4] == "lambda_nm";
    if (!(header.size() == 4 || has_lambda) || header[0] != "x" || header[1] != "y" || header[2] != "u" ||
        header[3] != "v")
      throw Error(points_path + ":1", fmt::format("header '{}': expected x,y,u,v or x,y,u,v,lambda_nm", line));

    std::unique_ptr<AtomicOutput> output;
    if (!out_path.empty()) output = std::make_unique<AtomicOutput>(out_path);
    std::ostream& out = output ? output->stream() : std::cout;
    out << (light ? "x,y,dx,dy,sensor_x,sensor_y,weight,valid,iterations,reason\n"
                  : "x,y,dx,dy,weight,valid,iterations,reason\n");
    const char* names[] = {"x", "y", "u", "v", "lambda_nm"};
    while (std::getline(file, line)) {
      ++line_number;
      const std::string where = points_path + ":" + std::to_string(line_number);
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      const auto fields = split_fields(line);
      if (fields.size() != header.size())
        throw Error(where, fmt::format("{} fields, the header has {}", fields.size(), header.size()));
      double v[5] = {0, 0, 0, 0, compiled.wavelength_nm};
      for (std::size_t k = 0; k < fields.size(); ++k) {
        char* end = nullptr;
        v[k] = std::strtod(fields[k].c_str(), &end);
        if (fields[k].empty() || *end != '\0' || !std::isfinite(v[k]))
          throw Error(where, fmt::format("{} '{}' is not a finite number", names[k], fields[k]));
      }
      if (!(v[2] * v[2] + v[3] * v[3] <= 1))
        throw Error(where, fmt::format("stop point u = {}, v = {} is outside "
                                       "the unit disc (u^2 + v^2 must be <= 1)",
                                       v[2], v[3]));
      if (!(v[4] > 0)) throw Error(where, fmt::format("lambda_nm {} is not > 0", v[4]));
      if (!exact && compiled.num_vars == 4 && v[4] != compiled.wavelength_nm)
        throw Error(where, fmt::format("a point at {} nm, but the polynomials are for "
                                       "{} nm only (compile with --spectral)",
                                       v[4], compiled.wavelength_nm));
      const double sensor[2] = {v[0], v[1]}, uv[2] = {v[2], v[3]};
      if (light) {
        if (object_distance == 0 && !(v[0] * v[0] + v[1] * v[1] < 1))
          throw Error(where, fmt::format("direction dx = {}, dy = {} is not a direction (dx^2 + dy^2 must be < 1)",
                                         v[0], v[1]));
        const LightSample l = exact ? reference->trace_light(sensor, object_distance, uv, v[4], scale)
                                    : poly->trace_light(sensor, object_distance, uv, v[4], scale);
        if (l.valid)
          out << fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},1,{},{}\n", l.ray[0], l.ray[1],
                             l.ray[2], l.ray[3], l.sensor[0], l.sensor[1], l.weight, l.iterations,
                             describe(l.status, l.surface));
        else
          out << fmt::format("nan,nan,nan,nan,nan,nan,0,0,{},{}\n", l.iterations, describe(l.status, l.surface));
        continue;
      }
      const ApertureSample s =
          exact ? reference->sample(sensor, uv, v[4], scale) : poly->sample(sensor, uv, v[4], scale);
      if (s.valid)
        out << fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},1,{},{}\n", s.ray[0], s.ray[1], s.ray[2], s.ray[3],
                           s.weight, s.iterations, describe(s.status, s.surface));
      else
        out << fmt::format("nan,nan,nan,nan,0,0,{},{}\n", s.iterations, describe(s.status, s.surface));
    }
    if (output) output->commit();
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_sample_command() { return std::make_unique<SampleCommand>(); }

}  // namespace polyopt::cli
