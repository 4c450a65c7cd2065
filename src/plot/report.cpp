#include "plot/report.h"

#include <fmt/format.h>

#include <cmath>

#include "plot/svg.h"

namespace polyopt::plot {
namespace {

std::string number(double v, const char* format = "{:.4g}") {
  return std::isfinite(v) ? fmt::format(format, v)
                          : (std::isnan(v) ? "&ndash;" : (v > 0 ? "&infin;" : "&minus;&infin;"));
}

std::string row(const std::vector<std::string>& cells, const char* tag = "td") {
  std::string r = "<tr>";
  for (const auto& c : cells) r += fmt::format("<{0}>{1}</{0}>", tag, c);
  return r + "</tr>\n";
}

std::string material_name(const OpticalMaterial& m) {
  if (m.is_air()) return "air";
  return svg::escape(m.maker().empty() ? m.name() : m.maker() + ":" + m.name());
}

std::string profile_name(const Surface& s) {
  std::string p = s.profile == Profile::cylindrical_x   ? "cylinder x"
                  : s.profile == Profile::cylindrical_y ? "cylinder y"
                                                        : "";
  if (s.conic != 0) p += (p.empty() ? "" : ", ") + fmt::format("k = {:g}", s.conic);
  if (s.is_aspheric()) p += (p.empty() ? "" : ", ") + fmt::format("{} aspheric terms", s.aspheric.size());
  if (s.reflect) p += (p.empty() ? "" : ", ") + std::string("mirror");
  return p;
}

std::string prescription_table(const Lens& lens, double lambda) {
  std::string t = "<table>\n" + row({"#", "radius (mm)", "thickness (mm)", "material after",
                                     fmt::format("n at {:.1f} nm", lambda), "semi-diameter (mm)", "shape"},
                                    "th");
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const Surface& s = lens.surfaces[i];
    t += row({std::to_string(i), s.stop ? "stop" : (s.radius == 0 ? "flat" : number(s.radius, "{:.4f}")),
              number(s.thickness, "{:.4f}"), material_name(s.material), number(s.material.get_index(lambda), "{:.5f}"),
              number(s.semi_diameter, "{:.3f}") +
                  (s.obscuration > 0 ? " (obscured to " + number(s.obscuration, "{:.3f}") + ")" : ""),
              profile_name(s)});
  }
  return t + "</table>\n";
}

std::string paraxial_table(const ParaxialData& p) {
  std::string t = "<table>\n" + row({"", "x section", "y section"}, "th");
  auto both = [&](const char* name, double SectionData::*field) {
    t += row({name, number(p.x.*field), number(p.y.*field)});
  };
  both("effective focal length (mm)", &SectionData::efl);
  both("back focal length (mm)", &SectionData::bfl);
  both("image distance after last vertex (mm)", &SectionData::image_distance);
  both("magnification", &SectionData::magnification);
  both("entrance pupil after first vertex (mm)", &SectionData::entrance_pupil);
  both("entrance pupil semi-diameter (mm)", &SectionData::entrance_pupil_semi_diameter);
  both("f-number", &SectionData::f_number);
  return t + "</table>\n";
}

std::string compile_table(const CompiledLens& c) {
  std::size_t main_terms = 0;
  for (const auto& p : c.main) main_terms += p.num_terms();
  std::string t = "<table class=\"facts\">\n";
  t +=
      row({"method", c.domain.fitted ? "least-squares fit to exactly traced rays" : "Taylor expansion about the axis"});
  t += row({"degree", std::to_string(c.degree)});
  t += row({"variables", c.num_vars == 5 ? "x, y, dx, dy, &lambda; &minus; &lambda;0" : "x, y, dx, dy"});
  t += row({"&lambda;0", fmt::format("{:.2f} nm", c.wavelength_nm)});
  t += row({"terms", fmt::format("{} total: {} ray map, {} transmittance, {} in {} aperture tests", total_terms(c),
                                 main_terms, c.modulation.num_terms(), aperture_terms(c), c.apertures.size())});
  t += row({"image plane", fmt::format("{:.4f} mm after the last vertex", c.image_distance_mm)});
  t += row({"compile time", fmt::format("{:.1f} ms", 1000 * c.compile_seconds)});
  if (c.domain.fitted) {
    t += row(
        {"training", fmt::format("{} rays, RMS {} &micro;m on them", c.fit.train_rays, number(c.fit.train_rms_um))});
    t += row({"domain", svg::escape(c.domain.describe(c.num_vars))});
  }
  return t + "</table>\n";
}

std::string accuracy_table(const Accuracy& a) {
  std::string t = "<table>\n" + row({"field zone", "rays", "RMS (&micro;m)", "p99 (&micro;m)", "max (&micro;m)",
                                     "RMS direction", "max transmittance error"},
                                    "th");
  auto zone = [&](const char* name, const ZoneErrors& z) {
    t += row({name, std::to_string(z.rays), number(z.rms_position_um), number(z.p99_position_um),
              number(z.max_position_um), number(z.rms_direction, "{:.3g}"), number(z.max_transmittance, "{:.3g}")});
  };
  zone("0&ndash;50 %", a.zones[0]);
  zone("50&ndash;80 %", a.zones[1]);
  zone("80&ndash;100 %", a.zones[2]);
  zone("0&ndash;80 %", a.inner);
  zone("all", a.all);
  t += "</table>\n";
  t += fmt::format(
      "<p>{} rays: the exact tracer passes {}, the polynomials {}; vignetting agrees for {:.2f} % of them.</p>\n",
      a.rays, a.valid_reference, a.valid_test, 100 * a.vignetting_agreement);
  return t;
}

}  // namespace

std::string html_report(const ReportInput& in) {
  const Lens& lens = *in.lens;
  const CompiledLens& c = *in.compiled;
  const std::string name = svg::escape(lens.name);
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  h += "<title>" + name + ": polyopt report</title>\n";
  h += "<style>\n"
       "body { font-family: Helvetica, Arial, sans-serif; color: #222; margin: 2em auto; max-width: 1000px; padding: 0 "
       "1em; }\n"
       "table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }\n"
       "th, td { border-bottom: 1px solid #ddd; padding: 0.25em 0.7em; text-align: right; }\n"
       "th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }\n"
       "h2 { border-bottom: 2px solid #2b4c6f; padding-bottom: 0.2em; margin-top: 2em; }\n"
       "figure { margin: 1em 0; } figure svg { max-width: 100%; height: auto; }\n"
       "figcaption { font-size: 0.9em; color: #555; }\n"
       ".source { font-size: 0.85em; color: #555; }\n"
       "table.facts td { text-align: left; }\n"
       "</style>\n</head>\n<body>\n";
  h += "<h1>" + name + "</h1>\n";
  if (!lens.source.empty()) h += "<p class=\"source\">" + svg::escape(lens.source) + "</p>\n";
  h += fmt::format("<p>Sensor {:.2f} &times; {:.2f} mm; object {}.</p>\n", lens.sensor_width_mm, lens.sensor_height_mm,
                   lens.object_at_infinity ? std::string("at infinity")
                                           : fmt::format("{:.2f} mm before the first vertex", lens.object_distance_mm));
  h += "<h2>Prescription</h2>\n" + prescription_table(lens, c.wavelength_nm);
  h += fmt::format("<h2>Paraxial data at {:.2f} nm</h2>\n", c.wavelength_nm) + paraxial_table(c.paraxial);
  h += "<h2>Compiled polynomials</h2>\n" + compile_table(c);
  h += "<h2>Accuracy per field zone</h2>\n<p>Image-plane position error of the polynomials against the exact tracer, " +
       svg::escape(in.accuracy_source) + "; field zones are fractions of the sensor's half-diagonal.</p>\n" +
       accuracy_table(in.accuracy);
  for (const auto& [kind, plot] : in.plots) {
    h += fmt::format("<h2 id=\"{0}\">{0}</h2>\n<figure>\n", kind->name);
    h += plot.svg_element;
    h += "<figcaption>" + svg::escape(kind->help) + "</figcaption>\n</figure>\n";
  }
  h += "<p class=\"source\">Written by polyopt report.</p>\n</body>\n</html>\n";
  return h;
}

}  // namespace polyopt::plot
