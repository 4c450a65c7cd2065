// Zemax OpticStudio sequential lens files (.zmx): one record per line, a four-letter keyword and
// its values; surface records are indented under their SURF line. Lengths are in the file's
// UNIT, curvatures in 1/UNIT, wavelengths (WAVM) in micrometres.
#include <fmt/format.h>

#include <filesystem>
#include <map>

#include "base/error.h"
#include "base/numbers.h"
#include "compile/import/lens_draft.h"
#include "optics/agf_catalog.h"

namespace polyopt {
namespace {

/// Surface types with an optical meaning polyopt's model does not have, and what they are.
const std::map<std::string, std::string>& refused_types() {
  static const std::map<std::string, std::string> t = {
      {"COORDBRK", "a coordinate break (tilt or decentre)"},
      {"TILTSURF", "a tilted surface"},
      {"DGRATING", "a diffraction grating"},
      {"ELLIGRAT", "a diffraction grating"},
      {"TOROIDAL", "a toroidal surface"},
      {"BICONICX", "a biconic surface"},
      {"BICONIC", "a biconic surface"},
      {"PARAXIAL", "a paraxial (ideal) lens"},
      {"ODDASPH", "an odd asphere"},
      {"SZERNSAG", "a Zernike sag surface"},
      {"GRID_SAG", "a grid sag surface"},
      {"NONSEQCO", "a non-sequential component"},
      {"BINARY_1", "a binary optic (diffractive)"},
      {"BINARY_2", "a binary optic (diffractive)"},
      {"GRIN", "a gradient-index surface"},
      {"USERSURF", "a user-defined surface"},
  };
  return t;
}

/// Records that change the optics in a way polyopt cannot represent.
const std::map<std::string, std::string>& refused_records() {
  static const std::map<std::string, std::string> r = {
      {"SCBD", "a tilt or decentre of the surface"},
      {"DECX", "a decentre"},
      {"DECY", "a decentre"},
      {"TILT", "a tilt"},
      {"NSOB", "a non-sequential object"},
      {"ELOB", "an elliptical obscuration"},
      {"RECT", "a rectangular aperture"},
      {"ELAP", "an elliptical aperture"},
      {"SQAP", "a rectangular aperture"},
      {"GRIN", "a gradient index"},
  };
  return r;
}

double unit_of(const std::string& word, const std::string& at) {
  const std::string u = upper(word);
  if (u == "MM") return 1.0;
  if (u == "CM") return 10.0;
  if (u == "IN" || u == "INCH" || u == "INCHES") return 25.4;
  if (u == "M" || u == "METER" || u == "METERS") return 1000.0;
  throw Error(at, "UNIT '" + word + "' is not one of MM, CM, IN, METER");
}

std::string joined(const std::vector<std::string>& words, const char* separator) {
  std::string text;
  for (const auto& w : words) text += (text.empty() ? "" : separator) + w;
  return text;
}

/// What GCAT names, found: NAME.agf next to the file, then in the catalogue directories.
struct GlassCatalogs {
  std::vector<std::string> searched;        ///< the directories, in order
  std::vector<std::string> found, missing;  ///< catalogue names
  std::vector<std::string> files;           ///< absolute paths of the files found, loaded
  /// For the error of a glass found nowhere: where the catalogues were looked for.
  std::string where_looked() const {
    std::string text;
    if (!files.empty()) text += "; loaded " + joined(files, ", ");
    if (!missing.empty()) {
      std::vector<std::string> names;
      for (const auto& m : missing) names.push_back(m + ".agf");
      text += "; " + joined(names, ", ") + " not found in " +
              (searched.empty() ? std::string("any directory") : joined(searched, ", ")) +
              " (the file's directory, --glass-catalog-dir, POLYOPT_AGF_PATH)";
    }
    return text;
  }
};

GlassCatalogs load_named_catalogs(const std::vector<std::string>& makers, const std::string& where) {
  GlassCatalogs c;
  if (where != "<stdin>") {
    const std::string dir = std::filesystem::path(where).parent_path().string();
    c.searched.push_back(dir.empty() ? "." : dir);
  }
  for (const std::string& dir : glass_catalog_dirs()) c.searched.push_back(dir);
  for (const std::string& maker : makers) {
    std::string file;
    for (const std::string& dir : c.searched)
      if (!(file = find_agf_file(dir, maker)).empty()) break;
    if (file.empty()) {
      c.missing.push_back(maker);
      continue;
    }
    load_glass_catalog(file);
    c.found.push_back(maker);
    std::error_code ec;
    const std::filesystem::path absolute = std::filesystem::absolute(file, ec);
    c.files.push_back(ec ? file : absolute.lexically_normal().string());
  }
  return c;
}

}  // namespace

ImportedLens import_zemax(const std::string& bytes, const std::string& where) {
  const std::string text = decode_text(bytes);
  LensDraft d;
  d.where = where;
  d.format = "Zemax .zmx";
  double unit = 1.0;
  std::vector<std::string> makers;
  std::size_t gcat_line = 0;
  std::map<int, double> wavelengths_um;
  int primary_wavelength = 1;
  int field_type = 0;
  std::vector<double> field_x, field_y;
  double entrance_pupil_diameter = NAN;

  // The surfaces as read (object surface 0 first, image surface last), with the line of each.
  struct Raw {
    DraftSurface s;
    double curvature = 0;
    bool object_infinite = false;
    bool stop = false;
    std::string glass_line;
    std::vector<std::string> glass;  // the GLAS record's words
    std::size_t glass_line_number = 0;
    double clear_radius = 0;
    double obscuration = 0;
    std::vector<double> parm;
  };
  std::vector<Raw> raw;
  const std::vector<std::string> lines = split_lines(text);
  for (std::size_t line_number = 1; line_number <= lines.size(); ++line_number) {
    const std::string& line = lines[line_number - 1];
    const auto words = split_words(line);
    if (words.empty()) continue;
    const std::string at = fmt::format("{}:{}", where, line_number);
    const std::string key = upper(words[0]);
    auto number = [&](std::size_t k) -> double {
      double v = 0;
      if (k >= words.size()) throw Error(at, key + " needs a value after '" + words.back() + "'");
      if (upper(words[k]) == "INFINITY") return INFINITY;
      if (!parse_number(words[k], v)) throw Error(at, key + ": '" + words[k] + "' is not a number");
      return v;
    };
    auto current = [&]() -> Raw& {
      if (raw.empty()) throw Error(at, key + " before the first SURF record");
      return raw.back();
    };
    if (const auto r = refused_records().find(key); r != refused_records().end())
      throw Error(at, fmt::format("{} is {}, which polyopt cannot import", key, r->second));
    if (key == "MODE") {
      if (words.size() > 1 && upper(words[1]) != "SEQ")
        throw Error(at, "MODE " + words[1] + ": non-sequential files cannot be imported (only MODE SEQ)");
    } else if (key == "NAME") {
      const auto p = line.find_first_not_of(" \t", line.find(words[0]) + words[0].size());
      if (p != std::string::npos) d.name = line.substr(p);
    } else if (key == "UNIT") {
      if (words.size() < 2) throw Error(at, "UNIT needs a unit");
      unit = unit_of(words[1], at);
    } else if (key == "ENPD") {
      entrance_pupil_diameter = number(1);
    } else if (key == "FNUM") {
      d.f_number = number(1);
    } else if (key == "GCAT") {
      makers.assign(words.begin() + 1, words.end());
      gcat_line = line_number;
    } else if (key == "FTYP") {
      field_type = whole_number(number(2), "FTYP's field type", at);
    } else if (key == "XFLN" || key == "YFLN") {
      auto& f = key == "XFLN" ? field_x : field_y;
      for (std::size_t k = 1; k < words.size(); ++k) f.push_back(number(k));
    } else if (key == "WAVM") {
      wavelengths_um[whole_number(number(1), "WAVM's wavelength number", at)] = number(2);
    } else if (key == "PWAV") {
      primary_wavelength = whole_number(number(1), "PWAV", at);
    } else if (key == "SURF") {
      raw.emplace_back();
      raw.back().s.origin = fmt::format("line {} (SURF {})", line_number, words.size() > 1 ? words[1] : "?");
    } else if (key == "TYPE") {
      const std::string type = words.size() > 1 ? upper(words[1]) : "";
      if (const auto t = refused_types().find(type); t != refused_types().end())
        throw Error(at, fmt::format("TYPE {} is {}, which polyopt cannot import", type, t->second));
      if (type != "STANDARD" && type != "EVENASPH")
        throw Error(at, "TYPE " + type + ": polyopt imports the surface types STANDARD and EVENASPH only");
      (void)current();
    } else if (key == "CURV") {
      current().curvature = number(1);
    } else if (key == "DISZ") {
      Raw& r = current();
      const double v = number(1);
      if (std::isinf(v))
        r.object_infinite = true;
      else
        r.s.thickness = v;
    } else if (key == "CONI") {
      current().s.conic = number(1);
    } else if (key == "PARM") {
      Raw& r = current();
      const int k = whole_number(number(1), "PARM's parameter number", at);
      if (k < 1 || k > 16) throw Error(at, fmt::format("PARM {}: the parameter number must be 1 to 16", k));
      if (r.parm.size() < static_cast<std::size_t>(k)) r.parm.resize(static_cast<std::size_t>(k), 0.0);
      r.parm[static_cast<std::size_t>(k - 1)] = number(2);
      if (k == 1 && r.parm[0] != 0.0)
        throw Error(at, fmt::format("PARM 1 = {} is an r^2 term of an even asphere, which polyopt's aspheres "
                                    "(from r^4) do not have",
                                    r.parm[0]));
    } else if (key == "GLAS") {
      Raw& r = current();
      r.glass.assign(words.begin() + 1, words.end());
      r.glass_line_number = line_number;
    } else if (key == "DIAM") {
      current().s.semi_diameter = number(1);
    } else if (key == "CLAP" || key == "FLAP") {
      Raw& r = current();
      // CLAP r1 r2: clear between the radii, so an inner radius is a central obscuration.
      if (key == "CLAP" && number(1) > 0) r.obscuration = number(1);
      r.clear_radius = number(2);
    } else if (key == "OBSC") {
      // A circular obscuration, OBSC r1 r2: opaque between the radii; from the centre, a disc.
      if (number(1) != 0.0)
        throw Error(at, fmt::format("OBSC with a minimum radius of {} is a ring-shaped obscuration, which polyopt "
                                    "cannot import (a centred disc, OBSC 0 R, it can)",
                                    words[1]));
      if (!(number(2) > 0))
        throw Error(at, fmt::format("OBSC: the obscuration's radius must be > 0, got {}", words[2]));
      current().obscuration = number(2);
    } else if (key == "OBDC") {
      // The decentre of a surface's aperture: only a centred one can be imported.
      if ((words.size() > 1 && number(1) != 0.0) || (words.size() > 2 && number(2) != 0.0))
        throw Error(at, "OBDC is a decentred aperture or obscuration, which polyopt cannot import");
    } else if (key == "STOP") {
      current().stop = true;
    } else {
      d.skipped.insert(key);
    }
  }

  if (raw.size() < 3) throw Error(where, "a lens needs an object surface, at least one surface and an image surface");
  // The object.
  if (!raw.front().glass.empty()) throw Error(where + ": " + raw.front().s.origin, "the object space must be air");
  if (raw.front().object_infinite) {
    d.object_at_infinity = true;
  } else {
    d.object_at_infinity = false;
    d.object_distance_mm = raw.front().s.thickness * unit;
    if (!(d.object_distance_mm > 0))
      throw Error(where + ": " + raw.front().s.origin,
                  fmt::format("the object distance (DISZ) must be > 0 or INFINITY, got {}", raw.front().s.thickness));
  }
  // The catalogues GCAT names, loaded where found, before the glasses are looked up.
  const GlassCatalogs catalogs = load_named_catalogs(makers, where);
  d.glass_catalogs = catalogs.files;
  if (!makers.empty()) {
    std::string said = fmt::format("GCAT (line {}) {}: ", gcat_line, joined(makers, " "));
    std::vector<std::string> found;
    for (std::size_t k = 0; k < catalogs.found.size(); ++k)
      found.push_back(catalogs.found[k] + " from " + catalogs.files[k]);
    if (!found.empty()) said += "loaded " + joined(found, ", ");
    if (!catalogs.missing.empty())
      said += std::string(found.empty() ? "" : "; ") + "no " + joined(catalogs.missing, ", ") + " catalogue in " +
              (catalogs.searched.empty() ? std::string("any directory") : joined(catalogs.searched, ", ")) +
              ": their glasses are looked up in polyopt's built-in catalogue";
    d.warnings.push_back(said);
  }
  // The surfaces between object and image.
  nlohmann::ordered_json medium = "air";
  for (std::size_t i = 1; i + 1 < raw.size(); ++i) {
    Raw& r = raw[i];
    DraftSurface s = r.s;
    s.radius = r.curvature != 0.0 ? unit / r.curvature : 0.0;
    s.thickness *= unit;
    s.semi_diameter = (r.clear_radius > 0 ? r.clear_radius : r.s.semi_diameter) * unit;
    s.obscuration = r.obscuration * unit;
    for (std::size_t k = 1; k < r.parm.size(); ++k)
      s.aspheric.push_back(r.parm[k] * std::pow(unit, 1.0 - 2.0 * static_cast<double>(k + 1)));
    while (!s.aspheric.empty() && s.aspheric.back() == 0.0) s.aspheric.pop_back();
    if (r.object_infinite) throw Error(where + ": " + s.origin, "DISZ INFINITY is allowed on the object surface only");
    if (r.glass.empty()) {
      medium = "air";
    } else {
      const std::string at = fmt::format("{}:{}", where, r.glass_line_number);
      const std::string name = r.glass[0];
      std::vector<double> model;  // the words after the name: solve flags, then nd, vd, dPgF
      for (std::size_t k = 1; k < r.glass.size(); ++k) {
        double v = 0;
        model.push_back(parse_number(r.glass[k], v) ? v : kNaN);
      }
      const double nd = model.size() > 2 ? model[2] : 0.0, vd = model.size() > 3 ? model[3] : 0.0;
      if (upper(name) == "MIRROR") {
        s.reflect = true;  // the medium stays the one before the mirror
      } else if (upper(name) == "___BLANK" || name.empty()) {
        if (!(nd >= 1.0)) throw Error(at, "a model glass (___BLANK) needs nd >= 1, got " + fmt::format("{}", nd));
        medium = vd > 0 ? nlohmann::ordered_json{{"nd", nd}, {"vd", vd}} : nlohmann::ordered_json{{"n", nd}};
      } else if (const std::string found = find_catalogue_glass(name, makers, false); !found.empty()) {
        medium = found;
      } else if (nd >= 1.0 && vd > 0) {
        medium = {{"nd", nd}, {"vd", vd}};
        d.notes.push_back(fmt::format("glass {} ({}) is not in polyopt's catalogue: its model nd {}, vd {} is used",
                                      name, s.origin, nd, vd));
      } else {
        std::string cats;
        for (const auto& m : makers) cats += (cats.empty() ? "" : " ") + m;
        throw Error(at, "glass '" + name + "' is in none of the catalogues (GCAT " + cats +
                            ") nor in polyopt's built-in catalogue" + catalogs.where_looked() + glass_suggestion(name));
      }
    }
    s.material = medium;
    if (r.stop) d.marked_stop = static_cast<int>(d.surfaces.size());
    d.surfaces.push_back(s);
  }
  if (raw.back().stop) throw Error(where + ": " + raw.back().s.origin, "the image surface cannot be the stop");
  if (raw.back().curvature != 0.0)
    d.notes.push_back("the image surface is curved in the file; polyopt's image plane is flat");
  if (raw.front().stop) throw Error(where + ": " + raw.front().s.origin, "the object surface cannot be the stop");

  // Wavelength, pupil and field.
  if (const auto w = wavelengths_um.find(primary_wavelength); w != wavelengths_um.end())
    d.wavelength_nm = std::round(w->second * 1e9) / 1e6;  // um -> nm, without the binary residue of 0.5875618 * 1000
  if (entrance_pupil_diameter > 0) d.entrance_pupil_semi_diameter = entrance_pupil_diameter * unit / 2;
  double field = 0;
  for (std::size_t k = 0; k < std::max(field_x.size(), field_y.size()); ++k)
    field = std::max(field, std::hypot(k < field_x.size() ? field_x[k] : 0.0, k < field_y.size() ? field_y[k] : 0.0));
  if (field > 0) {
    if (field_type == 0 && d.object_at_infinity)
      d.field_angle_deg = field;
    else if (field_type == 1 && !d.object_at_infinity)
      d.object_height_mm = field * unit;
    else if (field_type == 2 || field_type == 3)
      d.image_height_mm = field * unit;
    else
      d.notes.push_back(fmt::format("field type {} (FTYP) is not imported; the sensor is estimated", field_type));
  }
  return finish_draft(std::move(d));
}

}  // namespace polyopt
