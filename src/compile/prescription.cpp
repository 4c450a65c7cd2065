#include "compile/prescription.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/json_fields.h"
#include "base/numbers.h"
#include "compile/import/lens_import.h"
#include "optics/agf_catalog.h"
#include "optics/paraxial.h"
#include "optics/ray_transfer.h"

namespace polyopt {
namespace {

using json = nlohmann::json;

std::string number_text(double v) { return fmt::format("{}", v); }

/// Reads one JSON object's fields (base/json_fields.h).
using Fields = JsonFields<json>;

OpticalMaterial parse_material(const json& v, const std::string& where, const std::string& pointer) {
  if (v.is_string()) {
    const std::string name = v.get<std::string>();
    try {
      return OpticalMaterial(name);
    } catch (const Error& e) {
      throw Error(where + ": " + pointer, e.what());
    }
  }
  if (!v.is_object()) throw Error(where + ": " + pointer, "must be a glass name or an object, got " + describe_json(v));
  Fields f(v, where, pointer, {"nd", "vd", "n"});
  if (f.has("n")) {
    if (f.has("nd") || f.has("vd")) f.fail(pointer, "give either 'n' or 'nd' and 'vd', not both");
    const double n = f.number("n");
    if (!(n >= 1.0 && n < 5.0)) f.fail(f.at("n"), "must be a refractive index between 1 and 5, got " + number_text(n));
    return OpticalMaterial::constant(n);
  }
  const double nd = f.number("nd");
  const double vd = f.number("vd");
  if (!(nd >= 1.0 && nd < 5.0))
    f.fail(f.at("nd"), "must be a refractive index between 1 and 5, got " + number_text(nd));
  if (!(vd > 0.0 && vd < 200.0)) f.fail(f.at("vd"), "must be an Abbe number between 0 and 200, got " + number_text(vd));
  return OpticalMaterial::from_abbe(nd, vd);
}

/// One thin-film layer: its index ("index": n, or "material": "MgF2" or a catalogue glass, whose
/// index is taken at the layer's wavelength) and its thickness ("thickness_nm", or
/// "quarter_wave_nm": a quarter-wave layer at that wavelength).
ThinFilmLayer parse_layer(const json& v, const std::string& where, const std::string& pointer) {
  Fields f(v, where, pointer, {"index", "material", "thickness_nm", "quarter_wave_nm"});
  if (f.has("index") == f.has("material")) f.fail(pointer, "give the layer's 'index' or its 'material' (one of them)");
  if (f.has("thickness_nm") == f.has("quarter_wave_nm"))
    f.fail(pointer, "give the layer's 'thickness_nm' or its 'quarter_wave_nm' (one of them)");
  const double quarter_wave = f.has("quarter_wave_nm") ? f.positive("quarter_wave_nm") : kNaN;
  ThinFilmLayer layer;
  if (f.has("index")) {
    layer.index = f.number("index");
    if (!(layer.index >= 1.0 && layer.index < 5.0))
      f.fail(f.at("index"), "must be a refractive index between 1 and 5, got " + number_text(layer.index));
  } else {
    const std::string name = f.text("material");
    std::string key;
    for (const char c : name) key += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (key == "MGF2") {
      layer.index = kMgF2Index;
    } else {
      try {
        const OpticalMaterial m(name);
        const double lambda = std::isnan(quarter_wave) ? kLambdaD : quarter_wave;
        if (!m.in_range(lambda))
          f.fail(f.at("material"), fmt::format("{} nm is outside the range of glass {} ({:g} to {:g} nm)",
                                               number_text(lambda), m.name(), m.min_lambda_nm(), m.max_lambda_nm()));
        layer.index = m.get_index(lambda);
      } catch (const Error& e) {
        if (e.where().empty())
          f.fail(f.at("material"), std::string(e.what()) +
                                       "; a coating layer is MgF2 (n = 1.38), "
                                       "a catalogue glass, or {\"index\": n}");
        throw;
      }
    }
  }
  if (f.has("thickness_nm")) {
    layer.thickness_nm = f.number("thickness_nm");
    if (!(layer.thickness_nm >= 0.0))
      f.fail(f.at("thickness_nm"), "must be >= 0 nm, got " + number_text(layer.thickness_nm) + " nm");
  } else {
    layer.thickness_nm = quarter_wave_thickness_nm(layer.index, quarter_wave);
  }
  return layer;
}

/// A surface's coating: "none", one layer (parse_layer's keys), or {"layers": [layer, ...]}.
Coating parse_coating(const json& v, const std::string& where, const std::string& pointer) {
  Coating coating;
  if (v.is_string() && v.get<std::string>() == "none") return coating;
  if (!v.is_object())
    throw Error(where + ": " + pointer,
                "must be \"none\", a layer {\"material\": \"MgF2\", \"quarter_wave_nm\": 550} "
                "or {\"layers\": [...]}, got " +
                    describe_json(v));
  if (!v.contains("layers")) {
    coating.layers.push_back(parse_layer(v, where, pointer));
    return coating;
  }
  Fields f(v, where, pointer, {"layers"});
  const json& layers = f.get("layers");
  if (!layers.is_array() || layers.empty())
    f.fail(f.at("layers"),
           "must be a non-empty array of layers {\"index\": n, \"thickness_nm\": t}, got " + describe_json(layers));
  for (std::size_t i = 0; i < layers.size(); ++i)
    coating.layers.push_back(parse_layer(layers[i], where, f.at("layers") + "/" + std::to_string(i)));
  return coating;
}

Surface parse_surface(const json& v, const std::string& where, const std::string& pointer) {
  Fields f(v, where, pointer,
           {"radius", "thickness", "material", "semi_diameter", "obscuration", "stop", "conic", "aspheric",
            "cylindrical", "reflect", "coating", "comment"});
  Surface s;
  s.stop = f.flag("stop");
  s.reflect = f.flag("reflect");
  if (s.stop && s.reflect) f.fail(f.at("reflect"), "the stop cannot be a mirror");
  s.radius = f.number_or("radius", 0.0);
  if (s.stop && s.radius != 0.0)
    f.fail(f.at("radius"), "the stop is a plane: radius must be absent or 0, got " + number_text(s.radius));
  s.thickness = f.number("thickness");
  s.semi_diameter = f.positive("semi_diameter");
  if (f.has("obscuration")) {
    // A centred opaque disc: it must leave a ring of the aperture clear.
    s.obscuration = f.number("obscuration");
    if (!(s.obscuration >= 0))
      f.fail(f.at("obscuration"),
             "must be >= 0 (the radius of the central obscuration), got " + number_text(s.obscuration) + " mm");
    if (!(s.obscuration < s.semi_diameter))
      f.fail(f.at("obscuration"), fmt::format("{} mm must be below the semi_diameter, {} mm: the obscuration would "
                                              "block the whole aperture",
                                              number_text(s.obscuration), number_text(s.semi_diameter)));
  }
  s.conic = f.number_or("conic", 0.0);
  if (f.has("aspheric")) {
    const json& a = f.get("aspheric");
    if (!a.is_array()) f.fail(f.at("aspheric"), "must be an array of numbers [A4, A6, ...], got " + describe_json(a));
    if (a.size() > 8) f.fail(f.at("aspheric"), fmt::format("at most 8 coefficients (A4 to A18), got {}", a.size()));
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string p = f.at("aspheric") + "/" + std::to_string(i);
      if (!a[i].is_number()) f.fail(p, "must be a number, got " + describe_json(a[i]));
      const double d = a[i].get<double>();
      if (!std::isfinite(d)) f.fail(p, "must be finite, got " + number_text(d));
      s.aspheric.push_back(d);
    }
    while (!s.aspheric.empty() && s.aspheric.back() == 0.0) s.aspheric.pop_back();
  }
  if (s.stop && (s.conic != 0.0 || !s.aspheric.empty() || f.has("cylindrical")))
    f.fail(pointer, "the stop is a plane: it has no conic, aspheric or cylindrical shape");
  if ((s.conic != 0.0 || !s.aspheric.empty()) && s.radius == 0.0 && s.aspheric.empty())
    f.fail(f.at("conic"), "a conic needs a radius");
  if (f.has("cylindrical")) {
    const json& c = f.get("cylindrical");
    const std::string text = c.is_string() ? c.get<std::string>() : "";
    if (text == "x" || text == "X")
      s.profile = Profile::cylindrical_x;
    else if (text == "y" || text == "Y")
      s.profile = Profile::cylindrical_y;
    else
      f.fail(f.at("cylindrical"), "must be \"x\" (curved along x) or \"y\" (curved along y), got " + describe_json(c));
  }
  if (f.has("material"))
    s.material = parse_material(f.get("material"), where, f.at("material"));
  else if (!s.stop)
    f.require("material");
  if (f.has("coating")) {
    s.coating = parse_coating(f.get("coating"), where, f.at("coating"));
    if (!s.coating.empty() && (s.stop || s.reflect))
      f.fail(f.at("coating"), s.stop ? "the stop is not a glass surface: it takes no coating"
                                     : "a mirror reflects everything here: it takes no coating");
  }
  if (f.has("comment") && !f.get("comment").is_string())
    f.fail(f.at("comment"), "must be a string, got " + describe_json(f.get("comment")));
  return s;
}

}  // namespace

double surface_sag(const Surface& s, double x, double y) {
  // The tracer's own sag, so that the checks accept exactly the surfaces it can trace.
  BlockReason status = BlockReason::none;
  double z = 0, slope = 0;
  transfer::sag(s, transfer::rho2(s, x, y), z, slope, status);
  return status == BlockReason::none ? z : kNaN;
}

void check_lens_geometry(const Lens& lens, const std::string& where) {
  auto fail = [&](std::size_t i, const std::string& key, const std::string& what) {
    throw Error(where + ": /surfaces/" + std::to_string(i) + (key.empty() ? "" : "/" + key), what);
  };
  if (lens.surfaces.empty()) throw Error(where + ": /surfaces", "a lens needs at least one surface");
  int stops = 0;
  std::size_t stop_index = 0;
  double dir = 1.0;
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const Surface& s = lens.surfaces[i];
    if (!(s.semi_diameter > 0) || !std::isfinite(s.semi_diameter))
      fail(i, "semi_diameter", "must be > 0, got " + number_text(s.semi_diameter) + " mm");
    if (!(s.obscuration >= 0) || !(s.obscuration < s.semi_diameter))
      fail(i, "obscuration",
           fmt::format("must be >= 0 and below the semi_diameter ({} mm), got {} mm", number_text(s.semi_diameter),
                       number_text(s.obscuration)));
    if (s.stop) {
      ++stops;
      if (stops > 1)
        fail(i, "stop", fmt::format("a lens has one aperture stop, and surface {} is the stop already", stop_index));
      stop_index = i;
      if (!lens.medium_before(i).is_air() || !s.material.is_air())
        fail(i, "stop",
             "the stop must be in air, but the medium " +
                 std::string(!lens.medium_before(i).is_air() ? "before" : "after") + " it is " +
                 (!lens.medium_before(i).is_air() ? lens.medium_before(i).name() : s.material.name()));
    }
    // The rim must lie where the surface exists.
    const double sx = surface_sag(s, s.semi_diameter, 0.0), sy = surface_sag(s, 0.0, s.semi_diameter);
    if (std::isnan(sx) || std::isnan(sy)) {
      const double c = std::abs(s.curvature());
      const double limit = 1.0 / (c * std::sqrt(std::max(1e-300, 1.0 + s.conic)));
      fail(i, "semi_diameter",
           fmt::format("{} mm is larger than the surface allows (radius {} mm, conic {}: at most {:.6g} mm)",
                       number_text(s.semi_diameter), number_text(s.radius), number_text(s.conic), limit));
    }
    if (s.reflect) dir = -dir;
    if (s.thickness * dir < 0)
      fail(i, "thickness",
           fmt::format("must be {} here: the rays travel toward {}z after {} mirrors, got {} mm",
                       dir > 0 ? ">= 0" : "<= 0", dir > 0 ? "+" : "-",
                       dir > 0 ? "an even number of" : "an odd number of", number_text(s.thickness)));
    if (i + 1 < lens.surfaces.size()) {
      // Adjacent surfaces must not cross inside the smaller rim, along x and along y.
      const Surface& n = lens.surfaces[i + 1];
      const double rim = std::min(s.semi_diameter, n.semi_diameter);
      for (int axis = 0; axis < 2; ++axis) {
        for (int k = 1; k <= 64; ++k) {
          const double r = rim * k / 64.0;
          const double x = axis == 0 ? r : 0.0, y = axis == 0 ? 0.0 : r;
          const double gap = dir * (s.thickness + surface_sag(n, x, y) - surface_sag(s, x, y));
          if (std::isnan(gap)) break;
          if (gap < -1e-9)
            fail(i, "thickness",
                 fmt::format("surfaces {} and {} cross inside their rims: at {} = {:.4g} mm the gap is {:.4g} mm", i,
                             i + 1, axis == 0 ? "x" : "y", r, gap));
        }
      }
    }
  }
}

Lens parse_lens(const std::string& text, const std::string& where) {
  const json doc = parse_json<json>(text, where);
  Fields f(doc, where, "",
           {"name", "source", "focal_length_mm", "focal_length_x_mm", "f_number", "wavelength_nm", "object_distance_mm",
            "sensor", "notes", "glass_catalogs", "absorption", "surfaces"});
  // AGF catalogues named by the prescription, relative to its directory, before its glasses.
  if (f.has("glass_catalogs")) {
    const json& list = f.get("glass_catalogs");
    if (!list.is_array()) f.fail("/glass_catalogs", "must be an array of AGF file names, got " + describe_json(list));
    const std::filesystem::path base = std::filesystem::path(where).parent_path();
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string pointer = "/glass_catalogs/" + std::to_string(i);
      if (!list[i].is_string()) f.fail(pointer, "must be a file name, got " + describe_json(list[i]));
      const std::filesystem::path file = list[i].get<std::string>();
      load_glass_catalog((file.is_absolute() || base.empty() ? file : base / file).string());
    }
  }
  Lens lens;
  lens.name = f.text("name");
  if (lens.name.empty()) f.fail("/name", "must not be empty");
  if (f.has("source")) lens.source = f.text("source");
  if (f.has("notes")) (void)f.text("notes");
  if (f.has("focal_length_mm")) lens.focal_length_mm = f.number("focal_length_mm");
  if (f.has("focal_length_x_mm")) lens.focal_length_x_mm = f.number("focal_length_x_mm");
  if (f.has("f_number")) (void)f.positive("f_number");
  lens.wavelength_nm = f.has("wavelength_nm") ? f.positive("wavelength_nm") : 550.0;
  if (lens.wavelength_nm < 200 || lens.wavelength_nm > 20000)
    f.fail("/wavelength_nm", "must be between 200 and 20000 nm, got " + number_text(lens.wavelength_nm));
  if (f.has("object_distance_mm")) {
    const json& o = f.get("object_distance_mm");
    if (o.is_string() && o.get<std::string>() == "infinity") {
      lens.object_at_infinity = true;
    } else if (o.is_number()) {
      lens.object_distance_mm = f.positive("object_distance_mm");
      lens.object_at_infinity = false;
    } else {
      f.fail("/object_distance_mm", "must be a distance in mm or \"infinity\", got " + describe_json(o));
    }
  }
  if (f.has("absorption")) lens.absorption = f.flag("absorption");
  if (f.has("sensor")) {
    Fields s(f.get("sensor"), where, "/sensor", {"width_mm", "height_mm"});
    lens.sensor_width_mm = s.positive("width_mm");
    lens.sensor_height_mm = s.positive("height_mm");
  }
  f.require("surfaces");
  const json& surfaces = f.get("surfaces");
  if (!surfaces.is_array()) f.fail("/surfaces", "must be an array of surfaces, got " + describe_json(surfaces));
  if (surfaces.empty()) f.fail("/surfaces", "a lens needs at least one surface");
  for (std::size_t i = 0; i < surfaces.size(); ++i)
    lens.surfaces.push_back(parse_surface(surfaces[i], where, "/surfaces/" + std::to_string(i)));
  // The design wavelength must lie where every catalogue glass's formula is valid.
  for (std::size_t i = 0; i < lens.surfaces.size(); ++i) {
    const auto& m = lens.surfaces[i].material;
    if (!m.in_range(lens.wavelength_nm))
      throw Error(where + ": /wavelength_nm",
                  fmt::format("{} nm is outside the range of glass {} on surface {} ({:g} to {:g} nm)",
                              number_text(lens.wavelength_nm), m.name(), i, m.min_lambda_nm(), m.max_lambda_nm()));
  }
  check_lens_geometry(lens, where);
  // Without a marked stop, the rim that limits the axial beam is the stop, as in lens-design
  // programs.
  if (std::none_of(lens.surfaces.begin(), lens.surfaces.end(), [](const Surface& s) { return s.stop; }))
    lens.limiting_rim = static_cast<int>(find_aperture_stop(lens, lens.wavelength_nm));
  return lens;
}

Lens load_lens(const std::string& path, const std::string& format) {
  const std::string bytes = read_input(path);
  const std::string where = input_name(path);
  const LensFormat f = lens_format_of(path, format, bytes);
  if (f == LensFormat::json) return parse_lens(bytes, where);
  return parse_lens(import_lens(bytes, where, f).prescription.dump(), where);
}

Lens reversed_lens(const Lens& lens, double image_distance_mm) {
  // Mirror z: z' = -z. Every sag changes sign (radius and A terms negate, k stays), the surfaces
  // come in the opposite order, and each medium after a surface is the one before it originally.
  Lens r = lens;
  r.surfaces.clear();
  const std::size_t n = lens.surfaces.size();
  // The input plane is the image plane: a flat, index-matched plane with no rim of its own.
  Surface sensor;
  sensor.thickness = image_distance_mm;
  sensor.semi_diameter = kInfinity;
  r.surfaces.push_back(sensor);
  for (std::size_t j = 0; j < n; ++j) {
    const Surface& o = lens.surfaces[n - 1 - j];
    Surface s = o;
    s.radius = -o.radius;
    for (double& a : s.aspheric) a = -a;
    // Light coming from the image side meets a coating's layers in the opposite order.
    std::reverse(s.coating.layers.begin(), s.coating.layers.end());
    s.material = lens.medium_before(n - 1 - j);
    s.thickness = (n - 1 - j) > 0 ? lens.surfaces[n - 2 - j].thickness : 0.0;
    r.surfaces.push_back(s);
  }
  r.object_at_infinity = true;
  // The stop found by the rim rule stays the same rim (the reversed beam is the same beam).
  if (n > 0) r.limiting_rim = static_cast<int>(n - aperture_stop(lens));
  return r;
}

}  // namespace polyopt
