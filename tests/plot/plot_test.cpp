// The plot layer (src/plot/) and its commands (polyopt plot, polyopt report): the SVG writer and
// axes, every kind of plot of several corpus lenses rendered by a real SVG renderer (rsvg-convert)
// into a PNG that is not blank, with every coordinate inside the canvas; the layout's geometry
// against the prescription and the exact tracer; physical properties of what the other kinds
// draw; the report in headless Chromium; and the errors of bad options.
#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <png.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "compile/compiler.h"
#include "compile/prescription.h"
#include "optics/paraxial.h"
#include "optics/tracer.h"
#include "plot/axes.h"
#include "plot/plots.h"
#include "plot/svg.h"

namespace {

namespace fs = std::filesystem;
using namespace polyopt;
using plot::json;

std::string source_path(const std::string& relative) { return std::string(POLYOPT_SOURCE_DIR) + "/" + relative; }

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(out.good());
}

/// A fresh directory under /tmp, removed at the end of the test.
struct TempDir {
  std::string path;
  TempDir() {
    char name[] = "/tmp/polyopt_plot_XXXXXX";
    REQUIRE(::mkdtemp(name) != nullptr);
    path = name;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
  std::string operator/(const std::string& name) const { return path + "/" + name; }
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

int shell(const std::string& command) {
  const int rc = std::system(command.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
}

bool have_program(const std::string& name) { return shell("command -v " + name + " >/dev/null 2>&1") == 0; }

/// An 8-bit RGBA image read with libpng.
struct Image {
  int width = 0, height = 0;
  std::vector<unsigned char> rgba;
  /// Pixels that differ from white (or, for transparent pixels, that have any coverage).
  std::size_t inked() const {
    std::size_t n = 0;
    for (std::size_t i = 0; i + 3 < rgba.size(); i += 4) {
      const bool white = rgba[i] > 245 && rgba[i + 1] > 245 && rgba[i + 2] > 245;
      n += rgba[i + 3] > 16 && !white;
    }
    return n;
  }
};

Image read_png(const std::string& path) {
  Image image;
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  REQUIRE(png_image_begin_read_from_file(&png, path.c_str()) != 0);
  png.format = PNG_FORMAT_RGBA;
  image.width = static_cast<int>(png.width);
  image.height = static_cast<int>(png.height);
  image.rgba.resize(PNG_IMAGE_SIZE(png));
  REQUIRE(png_image_finish_read(&png, nullptr, image.rgba.data(), 0, nullptr) != 0);
  return image;
}

/// A small well-formedness check of the XML the writer emits: every tag closes in order, and
/// attribute values are quoted. Returns the first problem, or "".
std::string xml_problem(const std::string& text) {
  std::vector<std::string> open;
  std::size_t i = 0;
  if (text.rfind("<?xml", 0) == 0) i = text.find("?>") + 2;
  while ((i = text.find('<', i)) != std::string::npos) {
    const std::size_t end = text.find('>', i);
    if (end == std::string::npos) return "unclosed tag at " + std::to_string(i);
    std::string tag = text.substr(i + 1, end - i - 1);
    if (tag.empty()) return "empty tag";
    if (tag[0] == '/') {
      if (open.empty() || open.back() != tag.substr(1)) return "mismatched </" + tag.substr(1) + ">";
      open.pop_back();
    } else if (tag.back() != '/') {
      open.push_back(tag.substr(0, tag.find_first_of(" \n")));
    }
    if (std::count(tag.begin(), tag.end(), '"') % 2) return "odd quotes in <" + tag + ">";
    i = end + 1;
  }
  if (!open.empty()) return "<" + open.back() + "> never closed";
  return "";
}

/// Every coordinate attribute of the SVG (x, y, x1.., cx, cy, and the points of polylines),
/// checked against the viewBox. Returns the number of coordinates seen.
std::size_t check_inside_canvas(const std::string& svg) {
  std::smatch m;
  REQUIRE(std::regex_search(svg, m, std::regex(R"re(viewBox="0 0 ([0-9.]+) ([0-9.]+)")re")));
  const double w = std::stod(m[1]), h = std::stod(m[2]);
  std::size_t seen = 0;
  const std::regex attribute(R"re(\s(x|y|x1|x2|y1|y2|cx|cy)="(-?[0-9.]+)")re");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), attribute); it != std::sregex_iterator(); ++it) {
    const std::string name = (*it)[1];
    const double v = std::stod((*it)[2]);
    const double limit = name[0] == 'x' || name == "cx" ? w : h;
    INFO(name << "=" << v << " outside 0.." << limit);
    REQUIRE(v >= -0.01);
    REQUIRE(v <= limit + 0.01);
    ++seen;
  }
  const std::regex points(R"re(points="([^"]*)")re");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), points); it != std::sregex_iterator(); ++it) {
    std::istringstream in((*it)[1].str());
    std::string pair;
    while (in >> pair) {
      const auto comma = pair.find(',');
      const double x = std::stod(pair.substr(0, comma)), y = std::stod(pair.substr(comma + 1));
      INFO("point " << pair << " outside the " << w << " x " << h << " canvas");
      REQUIRE((x >= -0.01 && x <= w + 0.01 && y >= -0.01 && y <= h + 0.01));
      seen += 2;
    }
  }
  return seen;
}

/// Renders the SVG with rsvg-convert and checks the PNG: the canvas's size, and ink on it.
void check_renders(const std::string& svg, const std::string& where) {
  INFO("rsvg-convert renders the SVG: Debian librsvg2-bin, installed by scripts/setup.sh");
  REQUIRE(have_program("rsvg-convert"));
  TempDir dir;
  write_bytes(dir / "plot.svg", svg);
  INFO(where);
  REQUIRE(shell("rsvg-convert -f png -o " + quote(dir / "plot.png") + " " + quote(dir / "plot.svg") + " 2>" +
                quote(dir / "err")) == 0);
  const Image image = read_png(dir / "plot.png");
  std::smatch m;
  REQUIRE(std::regex_search(svg, m, std::regex(R"re(width="([0-9]+)" height="([0-9]+)")re")));
  CHECK(image.width == std::stoi(m[1]));
  CHECK(image.height == std::stoi(m[2]));
  // Not blank: a plot inks at least 1 % of its canvas.
  const double inked = static_cast<double>(image.inked()) / (image.width * image.height);
  INFO("inked fraction " << inked);
  CHECK(inked > 0.01);
}

const char* kLenses[] = {"singlet", "cooke_triplet", "anamorphic", "double_gauss_50mm", "fisheye"};

}  // namespace

TEST_CASE("svg: escaping, and a document that is well-formed XML", "[plot]") {
  CHECK(svg::escape("a < b & \"c\" > d") == "a &lt; b &amp; &quot;c&quot; &gt; d");
  svg::Document doc(200, 100);
  doc.title("t & t");
  doc.line({0, 0}, {200, 100}, {"#000"});
  doc.text({10, 20}, "<label>", {12, "start", "#222", true, -90});
  doc.polyline({{1, 2}, {3, 4}}, {"#f00", "none", 2, 0.5, "3 2"});
  const std::string file = doc.file();
  CHECK(xml_problem(file) == "");
  CHECK(file.find("&lt;label&gt;") != std::string::npos);
  CHECK(file.find("<script") == std::string::npos);
  CHECK(doc.element().rfind("<svg", 0) == 0);
}

TEST_CASE("axes: nice ticks cover the range in steps of 1, 2 or 5 times a power of ten", "[plot]") {
  for (auto r : {plot::Range{0, 1}, plot::Range{-37.2, 412.9}, plot::Range{0.00013, 0.00091}, plot::Range{-5, -4.99}}) {
    const auto t = plot::nice_ticks(r);
    INFO(r.lo << ".." << r.hi);
    REQUIRE(t.size() >= 2);
    REQUIRE(t.size() <= 12);
    const double step = t[1] - t[0];
    const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    CHECK((std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 || std::abs(mantissa - 5) < 1e-6));
    CHECK(t.front() >= r.lo - 1e-9 * step);
    CHECK(t.back() <= r.hi + 1e-9 * step);
    CHECK(t.front() - r.lo < step * (1 + 1e-9));
    CHECK(r.hi - t.back() < step * (1 + 1e-9));
  }
  CHECK(plot::tick_label(0.25, 0.05) == "0.25");
  CHECK(plot::tick_label(200, 50) == "200");
}

TEST_CASE("axes: drawing is clipped to the panel and equal aspect keeps the scale", "[plot]") {
  svg::Document doc(300, 200);
  plot::Axes ax(doc, 50, 20, 200, 100, {0, 10}, {0, 10});
  ax.equal_aspect();
  CHECK(ax.px(1) - ax.px(0) == Approx(ax.py(0) - ax.py(1)));
  // A line from far outside to far outside through the panel, and a spiral leaving it.
  ax.polyline({{-100, -100}, {100, 100}}, {"#000"});
  std::vector<std::array<double, 2>> spiral;
  for (int k = 0; k < 200; ++k) spiral.push_back({5 + 0.1 * k * std::cos(0.3 * k), 5 + 0.1 * k * std::sin(0.3 * k)});
  ax.polyline(spiral, {"#000"});
  const std::string text = doc.file();
  const std::regex points(R"re(points="([^"]*)")re");
  std::size_t n = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), points); it != std::sregex_iterator(); ++it) {
    std::istringstream in((*it)[1].str());
    std::string pair;
    while (in >> pair) {
      const double x = std::stod(pair.substr(0, pair.find(','))), y = std::stod(pair.substr(pair.find(',') + 1));
      CHECK(x >= 50 - 0.01);
      CHECK(x <= 250 + 0.01);
      CHECK(y >= 20 - 0.01);
      CHECK(y <= 120 + 0.01);
      ++n;
    }
  }
  CHECK(n > 20);
}

TEST_CASE("plot: every kind of several corpus lenses renders inside its canvas and is not blank", "[plot]") {
  std::vector<std::string> names(std::begin(kLenses), std::end(kLenses));
  names.push_back("singlet at 400 mm");  // a finite object: the beams start from an object point
  for (const std::string& name : names) {
    Lens lens = load_lens(source_path("lenses/" + name.substr(0, name.find(' ')) + ".json"));
    if (name.find(' ') != std::string::npos) {
      lens.object_at_infinity = false;
      lens.object_distance_mm = 400;
      lens.surfaces.back().thickness *= 1.15;  // near the focus for 400 mm
    }
    CompileOptions o;
    o.degree = 3;
    const CompiledLens compiled = compile_lens(lens, o);
    const plot::PlotInput input = plot::make_input(lens, &compiled, NAN, false);
    for (const plot::PlotKind& kind : plot::plot_kinds()) {
      const plot::Plot p = kind.draw(input);
      const std::string where = fmt::format("{} --kind {}", name, kind.name);
      INFO(where);
      CHECK(xml_problem(p.svg) == "");
      CHECK(p.svg.find("<script") == std::string::npos);
      CHECK(p.svg.find("href") == std::string::npos);
      CHECK(check_inside_canvas(p.svg) > 50);
      CHECK(p.data["kind"] == kind.name);
      check_renders(p.svg, where);
    }
  }
}

TEST_CASE("plot layout: a central obscuration is drawn and listed with its radius", "[plot]") {
  Lens lens = load_lens(source_path("lenses/cooke_triplet.json"));
  lens.surfaces[0].obscuration = 2.5;
  const plot::Plot p = plot::draw_layout(plot::make_input(lens, nullptr, NAN, false));
  const json& surfaces = p.data["sections"][0]["surfaces"];
  CHECK(double(surfaces[0]["obscuration_mm"]) == 2.5);
  CHECK_FALSE(surfaces[1].contains("obscuration_mm"));
  const plot::Plot clear =
      plot::draw_layout(plot::make_input(load_lens(source_path("lenses/cooke_triplet.json")), nullptr, NAN, false));
  CHECK(p.svg.size() > clear.svg.size());  // the disc's stroke
}

TEST_CASE("plot layout: vertices where the prescription puts them, rays ending where the exact tracer does", "[plot]") {
  for (const char* name : {"cooke_triplet", "anamorphic", "petzval"}) {
    INFO(name);
    const Lens lens = load_lens(source_path(std::string("lenses/") + name + ".json"));
    const plot::Plot p = plot::draw_layout(plot::make_input(lens, nullptr, NAN, false));
    const json& sections = p.data["sections"];
    REQUIRE(sections.size() == (std::string(name) == "anamorphic" ? 2u : 1u));
    for (const json& section : sections) {
      const double scale = section["px_per_mm"];
      const json& surfaces = section["surfaces"];
      REQUIRE(surfaces.size() == lens.surfaces.size());
      // The vertices: the cumulative thicknesses, drawn at one scale along z, on the axis.
      double z = 0;
      const double x0 = surfaces[0]["vertex_px"][0], axis_y = surfaces[0]["vertex_px"][1];
      for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
        CHECK(double(surfaces[i]["z_mm"]) == Approx(z).margin(1e-9));
        CHECK(double(surfaces[i]["vertex_px"][0]) == Approx(x0 + scale * z).margin(1e-6));
        CHECK(double(surfaces[i]["vertex_px"][1]) == Approx(axis_y).margin(1e-9));
        // The SVG has the vertex mark there.
        CHECK(p.svg.find(fmt::format(R"(cx="{:.2f}" cy="{:.2f}")", double(surfaces[i]["vertex_px"][0]), axis_y)) !=
              std::string::npos);
        z += lens.surfaces[i].thickness;
      }
      CHECK(double(section["image_plane"]["z_mm"]) == Approx(z).margin(1e-9));
      CHECK(double(section["image_plane"]["x_px"]) == Approx(x0 + scale * z).margin(1e-6));
      // The rays: traced again here, they end where the drawing says, and the drawing's last
      // point is that end on the image plane.
      const int axis = section["axis"] == "x" ? 0 : 1;
      std::size_t passed = 0, on_axis = 0;
      for (const json& ray : section["rays"]) {
        const RayIn in{ray["ray_in"][0], ray["ray_in"][1], ray["ray_in"][2], ray["ray_in"][3], lens.wavelength_nm};
        const TraceResult t = trace_exact(lens, in);
        REQUIRE(t.valid() == bool(ray["passed"]));
        if (!t.valid()) continue;
        ++passed;
        on_axis += double(ray["field"]) == 0;
        CHECK(double(ray["end_mm"][0]) == Approx(t.x).margin(1e-9));
        CHECK(double(ray["end_mm"][1]) == Approx(t.y).margin(1e-9));
        const double end = axis == 0 ? t.x : t.y;
        CHECK(double(ray["end_px"][0]) == Approx(x0 + scale * z).margin(1e-6));
        CHECK(double(ray["end_px"][1]) == Approx(axis_y - scale * end).margin(1e-6));
        CHECK(p.svg.find(fmt::format("{:.2f},{:.2f}\"", double(ray["end_px"][0]), double(ray["end_px"][1]))) !=
              std::string::npos);
      }
      // The whole on-axis fan passes, and each of the three fields has rays drawn.
      CHECK(on_axis == 7);
      CHECK(passed >= 15);
    }
  }
}

TEST_CASE("plot spots: the Airy disc follows the working f-number; the polynomial's spot the exact one", "[plot]") {
  const Lens lens = load_lens(source_path("lenses/singlet.json"));
  CompileOptions o;
  o.degree = 7;
  const CompiledLens compiled = compile_lens(lens, o);
  const plot::PlotInput input = plot::make_input(lens, &compiled, NAN, false);
  const plot::Plot p = plot::draw_spots(input);
  // A slow lens: NA = sin(atan(1 / 2N)), about 1 / 2N.
  const double na = p.data["image_na"], n = compiled.paraxial.y.f_number;
  INFO("NA " << na << ", f/" << n);
  CHECK(na == Approx(std::sin(std::atan(1 / (2 * n)))).epsilon(0.05));
  for (const json& cell : p.data["cells"]) {
    CHECK(double(cell["airy_radius_um"]) == Approx(0.61 * double(cell["wavelength_nm"]) / 1000 / na));
    CHECK(cell["exact_rays"] > 100);
    CHECK(double(cell["rms_poly_um"]) == Approx(double(cell["rms_exact_um"])).epsilon(0.2));
  }
}

TEST_CASE("plot distortion, vignetting and error: what the curves and maps say", "[plot]") {
  SECTION("a fisheye has strong barrel distortion, a triplet almost none") {
    for (const char* name : {"fisheye", "cooke_triplet"}) {
      const Lens lens = load_lens(source_path(std::string("lenses/") + name + ".json"));
      CompileOptions o;
      o.degree = 3;
      const CompiledLens compiled = compile_lens(lens, o);
      const plot::Plot p = plot::draw_distortion(plot::make_input(lens, &compiled, NAN, false));
      double first = NAN, last = NAN;
      for (const json& c : p.data["curve"])
        if (!c["exact_percent"].is_null()) {
          if (std::isnan(first)) first = c["exact_percent"];
          last = c["exact_percent"];
        }
      INFO(name << ": " << first << " % .. " << last << " %");
      if (std::string(name) == "fisheye") {
        CHECK(last < -20);
        CHECK(first > last);
      } else {
        CHECK(std::abs(first) < 0.5);  // distortion grows as h^2 from the axis
        CHECK(std::abs(last) < 5);
      }
    }
  }
  SECTION("relative illumination is 1 on axis and falls toward the corner") {
    const Lens lens = load_lens(source_path("lenses/cooke_triplet.json"));
    CompileOptions o;
    o.degree = 5;
    const CompiledLens compiled = compile_lens(lens, o);
    const plot::Plot p = plot::draw_vignetting(plot::make_input(lens, &compiled, NAN, false));
    const json& s = p.data["samples"];
    CHECK(double(s.front()["exact"]) == Approx(1.0));
    CHECK(double(s.front()["poly"]) == Approx(1.0));
    CHECK(double(s.back()["exact"]) < 0.95);
    for (const json& v : s) {
      CHECK(double(v["exact"]) <= 1.05);
      CHECK(double(v["poly"]) == Approx(double(v["exact"])).margin(0.1));
    }
  }
  SECTION("the error map shrinks as the degree grows, and its scale holds every value") {
    const Lens lens = load_lens(source_path("lenses/singlet.json"));
    double rms[2];
    for (int k = 0; k < 2; ++k) {
      CompileOptions o;
      o.degree = k == 0 ? 1 : 5;
      const CompiledLens compiled = compile_lens(lens, o);
      const plot::Plot p = plot::draw_error(plot::make_input(lens, &compiled, NAN, false));
      rms[k] = p.data["rms_um"];
      const double lo = p.data["scale_um"][0], hi = p.data["scale_um"][1];
      for (const json& map : p.data["maps"])
        for (const json& v : map["error_um"])
          if (!v.is_null()) {
            CHECK(double(v) <= hi);
            CHECK(std::max(double(v), 1e-4) >= lo * (1 - 1e-12));
          }
      CHECK(p.data["rays"] > 400);  // of the 2 x 17 x 17 rays of the two maps
    }
    INFO("RMS degree 1: " << rms[0] << " um, degree 5: " << rms[1] << " um");
    CHECK(rms[1] < rms[0] / 10);
  }
}

// --- The commands ------------------------------------------------------------------------------

#ifdef POLYOPT_BINARY
namespace {
struct Run {
  int status = -1;
  std::string out, err;
};
Run run_polyopt(const TempDir& dir, const std::string& args) {
  const std::string command = "cd " + quote(dir.path) + " && " + quote(POLYOPT_BINARY) + " " + args + " >" +
                              quote(dir / ".out") + " 2>" + quote(dir / ".err") + " </dev/null";
  Run r;
  r.status = shell(command);
  r.out = read_bytes(dir / ".out");
  r.err = read_bytes(dir / ".err");
  return r;
}
std::vector<std::string> outputs(const TempDir& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir.path))
    if (e.path().filename().string()[0] != '.') names.push_back(e.path().filename().string());
  return names;
}
}  // namespace

TEST_CASE("polyopt plot: --json is what the SVG file shows", "[cli][plot]") {
  TempDir dir;
  const Run r =
      run_polyopt(dir, "plot " + quote(source_path("lenses/tessar.json")) + " --kind layout -o tessar.svg --json");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = json::parse(r.out);
  const std::string svg = read_bytes(dir / "tessar.svg");
  CHECK(xml_problem(svg) == "");
  for (const json& ray : j["sections"][0]["rays"])
    if (ray["passed"])
      CHECK(svg.find(fmt::format("{:.2f},{:.2f}\"", double(ray["end_px"][0]), double(ray["end_px"][1]))) !=
            std::string::npos);
}

TEST_CASE("polyopt plot and report: bad options get clear errors and write nothing", "[cli][plot]") {
  const std::string lens = quote(source_path("lenses/singlet.json"));
  struct Case {
    std::string args, error;
    int status = 1;  // 2: a usage error found by CLI11 before the command runs
  };
  const Case cases[] = {
      {"plot " + lens + " --kind spot -o a.svg",
       "polyopt: error: --kind: unknown plot kind 'spot' (did you mean 'spots'?) (kinds: layout, spots, fans, "
       "distortion, vignetting, error)\n"},
      {"plot " + lens + " --kind layout -o a.png",
       "polyopt: error: -o: the output of polyopt plot is an SVG file (NAME.svg), got 'a.png'\n"},
      {"plot " + lens + " --kind error --degree 16 -o a.svg", "--degree"},
      {"plot missing.json --kind layout -o a.svg", "missing.json"},
      {"plot " + lens + " --kind layout --wavelength -5 -o a.svg",
       "polyopt: error: --wavelength: must be between 200 and 20000 nm, got -5\n"},
      {"plot " + lens + " --kind layout --degree 7 -o a.svg",
       "polyopt: error: --degree: --kind layout draws the exact tracer only; --degree has no effect on it\n"},
      {"report " + lens + " -o a.txt",
       "polyopt: error: -o: the output of polyopt report is an HTML file (NAME.html), got 'a.txt'\n"},
      {"report " + lens + " -o a.html --rays 0", "polyopt: error: --rays: Value 0 not in range 1 to 10000000\n", 2},
      {"report " + lens + " -o a.html --degree 0", "--degree"},
  };
  for (const Case& c : cases) {
    TempDir dir;
    const Run r = run_polyopt(dir, c.args);
    INFO(c.args << "\n" << r.err);
    CHECK(r.status == c.status);
    if (c.error.back() == '\n' && c.status == 1)
      CHECK(r.err == c.error);
    else
      CHECK(r.err.find(c.error) != std::string::npos);
    CHECK(outputs(dir).empty());
  }
}

TEST_CASE("polyopt report: a self-contained page that headless Chromium shows without errors", "[cli][plot]") {
  TempDir dir;
  const Run r =
      run_polyopt(dir, "report " + quote(source_path("lenses/cooke_triplet.json")) + " --degree 3 -o report.html");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const std::string html = read_bytes(dir / "report.html");
  // Self-contained: no script, nothing fetched (the only URL is the SVG namespace).
  CHECK(html.find("<script") == std::string::npos);
  CHECK(html.find("src=") == std::string::npos);
  CHECK(html.find("<link") == std::string::npos);
  CHECK(std::regex_replace(html, std::regex("http://www.w3.org/2000/svg"), "").find("http") == std::string::npos);
  for (const auto& kind : plot::plot_kinds())
    CHECK(html.find(std::string("<h2 id=\"") + kind.name) != std::string::npos);
  CHECK(html.find("Accuracy per field zone") != std::string::npos);
  CHECK(html.find("measured on the CPU") != std::string::npos);
  std::string chromium;
  for (const char* name : {"chromium", "chromium-browser", "google-chrome"})
    if (have_program(name)) {
      chromium = name;
      break;
    }
  if (chromium.empty()) {
    WARN("skipped the Chromium check: no chromium on PATH (Debian package chromium, in scripts/setup.sh)");
    return;
  }
  const std::string flags =
      " --headless --no-sandbox --disable-gpu --disable-dev-shm-usage --no-first-run "
      "--user-data-dir=" +
      quote(dir / ".profile") + " --enable-logging=stderr --v=0 ";
  const std::string url = quote("file://" + (dir / "report.html"));
  REQUIRE(shell("timeout 120 " + chromium + flags + "--window-size=1000,1600 --screenshot=" + quote(dir / "shot.png") +
                " " + url + " >/dev/null 2>" + quote(dir / ".chromium_err")) == 0);
  REQUIRE(shell("timeout 120 " + chromium + flags + "--dump-dom " + url + " >" + quote(dir / ".dom") + " 2>>" +
                quote(dir / ".chromium_err")) == 0);
  const std::string log = read_bytes(dir / ".chromium_err"), dom = read_bytes(dir / ".dom");
  INFO(log);
  // The page's console: Chromium logs its messages as "CONSOLE(line)" or ":CONSOLE:" lines.
  CHECK(log.find("CONSOLE") == std::string::npos);
  CHECK(dom.find("<svg") != std::string::npos);
  CHECK(dom.find("Prescription") != std::string::npos);
  const Image shot = read_png(dir / "shot.png");
  CHECK(shot.width == 1000);
  CHECK(static_cast<double>(shot.inked()) / (shot.width * shot.height) > 0.01);
}
#endif

TEST_CASE("plot pictures: every corpus lens has its layout in docs/images, linked from lenses/README.md", "[plot]") {
  const std::string readme = read_bytes(source_path("lenses/README.md"));
  std::size_t lenses = 0;
  for (const auto& entry : fs::directory_iterator(source_path("lenses"))) {
    const std::string name = entry.path().stem().string();
    if (entry.path().extension() != ".json" || name == "regression") continue;
    ++lenses;
    INFO(name << ": run bash scripts/plots.sh and link the picture");
    const std::string picture = "docs/images/layout_" + name + ".svg";
    CHECK(fs::exists(source_path(picture)));
    CHECK(readme.find("(../" + picture + ")") != std::string::npos);
    if (fs::exists(source_path(picture))) CHECK(xml_problem(read_bytes(source_path(picture))) == "");
  }
  CHECK(lenses >= 17);
}
