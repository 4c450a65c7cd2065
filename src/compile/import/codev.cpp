// Code V sequence files (.seq): commands of one or more words, several per line separated by
// ';', '!' starts a comment, case does not matter. S records give curvature (RDM N, the default
// these files assume) or radius (RDM Y), thickness and glass; lengths are in DIM's unit.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <map>

#include "base/error.h"
#include "compile/import/lens_draft.h"

namespace polyopt {
namespace {

const std::map<std::string, std::string>& refused_commands() {
  static const std::map<std::string, std::string> r = {
      {"ADE", "a tilt about x"},
      {"BDE", "a tilt about y"},
      {"CDE", "a tilt about z"},
      {"XDE", "a decentre along x"},
      {"YDE", "a decentre along y"},
      {"ZDE", "a decentre along z"},
      {"DAR", "a decentre-and-return"},
      {"BEN", "a bend (tilted mirror)"},
      {"REV", "a reverse decentre"},
      {"RET", "a return of coordinates"},
      {"HOE", "a holographic element"},
      {"DOE", "a diffractive element"},
      {"GRT", "a grating"},
      {"GRO", "a grating order"},
      {"GRS", "a grating spacing"},
      {"SPS", "a special surface type"},
      {"XTO", "an x toroid"},
      {"YTO", "a y toroid"},
      {"NSS", "a non-sequential surface"},
      {"GRN", "a gradient index"},
      {"REC", "a rectangular aperture"},
      {"ELL", "an elliptical aperture"},
      {"DEC", "a decentre"},
  };
  return r;
}

double dimension(const std::string& word, const std::string& at) {
  const std::string u = upper(word);
  if (u == "M" || u == "MM") return 1.0;
  if (u == "C" || u == "CM") return 10.0;
  if (u == "I" || u == "IN") return 25.4;
  throw Error(at, "DIM '" + word + "' is not one of M (mm), C (cm), I (inches)");
}

/// A Code V glass code nnn.vvv: nd = 1.nnn, vd = vv.v.
bool glass_code(const std::string& word, double& nd, double& vd) {
  const auto dot = word.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 >= word.size()) return false;
  for (std::size_t i = 0; i < word.size(); ++i)
    if (i != dot && !std::isdigit(static_cast<unsigned char>(word[i]))) return false;
  const std::string n = word.substr(0, dot), v = word.substr(dot + 1);
  if (n.size() > 6 || v.size() > 6) return false;  // six digits each at most, as Code V writes them
  nd = 1.0 + std::strtod(n.c_str(), nullptr) / std::pow(10.0, static_cast<double>(n.size()));
  vd = std::strtod(v.c_str(), nullptr) / std::pow(10.0, static_cast<double>(v.size()) - 2.0);
  return true;
}

}  // namespace

ImportedLens import_codev(const std::string& bytes, const std::string& where) {
  const std::string text = decode_text(bytes);
  LensDraft d;
  d.where = where;
  d.format = "Code V .seq";
  bool radius_mode = false;
  double unit = 1.0;
  std::vector<double> wavelengths;
  int reference = 0;
  double object_thickness = NAN;
  bool have_image = false;
  std::vector<double> field_angles, image_heights, object_heights;
  nlohmann::ordered_json medium = "air";
  // Lengths are scaled by DIM at the end, since DIM may come after the surfaces.
  double entrance_pupil_diameter = NAN;

  const std::vector<std::string> lines = split_lines(text);
  for (std::size_t line_number = 1; line_number <= lines.size(); ++line_number) {
    std::string line = lines[line_number - 1];
    if (const auto bang = line.find('!'); bang != std::string::npos) line.resize(bang);
    const std::string at = fmt::format("{}:{}", where, line_number);
    std::size_t cstart = 0;
    while (cstart <= line.size()) {
      std::size_t cend = line.find(';', cstart);
      if (cend == std::string::npos) cend = line.size();
      const auto words = split_words(line.substr(cstart, cend - cstart));
      cstart = cend + 1;
      if (words.empty()) continue;
      const std::string key = upper(words[0]);
      auto number = [&](std::size_t k) -> double {
        double v = 0;
        if (k >= words.size()) throw Error(at, key + " needs a value after '" + words.back() + "'");
        if (!parse_number(words[k], v)) throw Error(at, key + ": '" + words[k] + "' is not a number");
        return v;
      };
      auto current = [&]() -> DraftSurface& {
        if (d.surfaces.empty()) throw Error(at, key + " before the first S record");
        return d.surfaces.back();
      };
      if (const auto r = refused_commands().find(key); r != refused_commands().end())
        throw Error(at, fmt::format("{} is {}, which polyopt cannot import", key, r->second));
      if (key == "RDM") {
        radius_mode = words.size() < 2 || upper(words[1])[0] == 'Y';
      } else if (key == "DIM") {
        if (words.size() < 2) throw Error(at, "DIM needs a unit");
        unit = dimension(words[1], at);
      } else if (key == "SO") {
        object_thickness = number(2);
      } else if (key == "S" || key == "SI") {
        if (have_image) throw Error(at, "a surface after the image surface (SI)");
        if (std::isnan(object_thickness)) throw Error(at, "an S record before the object (SO)");
        if (key == "SI") {
          have_image = true;
          continue;
        }
        DraftSurface s;
        s.origin = fmt::format("line {} (S {})", line_number, d.surfaces.size() + 1);
        const double shape = number(1);
        s.radius = radius_mode ? shape : (shape != 0.0 ? 1.0 / shape : 0.0);
        s.thickness = number(2);
        if (words.size() > 3) {
          const std::string glass = words[3];
          double nd = 0, vd = 0;
          if (upper(glass) == "REFL") {
            s.reflect = true;
          } else if (upper(glass) == "AIR") {
            medium = "air";
          } else if (glass_code(glass, nd, vd)) {
            medium = {{"nd", nd}, {"vd", vd}};
          } else {
            // NAME_MAKER, as Code V names catalogue glasses (hyphens dropped: NBK7 = N-BK7).
            const auto underscore = glass.rfind('_');
            const std::string name = underscore == std::string::npos ? glass : glass.substr(0, underscore);
            std::vector<std::string> makers;
            if (underscore != std::string::npos) makers.push_back(glass.substr(underscore + 1));
            const std::string found = find_catalogue_glass(name, makers, true);
            if (found.empty())
              throw Error(at, "glass '" + glass + "' is not in polyopt's catalogue" + glass_suggestion(name));
            medium = found;
          }
        } else {
          medium = "air";
        }
        s.material = medium;
        d.surfaces.push_back(s);
      } else if (key == "STO" || key == "STOP") {
        (void)current();
        d.marked_stop = static_cast<int>(d.surfaces.size()) - 1;
      } else if (key == "ASP") {
        (void)current();
      } else if (key == "K") {
        current().conic = number(1);
      } else if (key.size() == 1 && key[0] >= 'A' && key[0] <= 'J') {
        DraftSurface& s = current();
        const std::size_t k = static_cast<std::size_t>(key[0] - 'A');
        if (k >= 8 && number(1) != 0.0)
          throw Error(
              at, fmt::format("{} = {} is an r^{} term; polyopt's aspheres end at r^18 (H)", key, words[1], 2 * k + 4));
        if (s.aspheric.size() <= k) s.aspheric.resize(k + 1, 0.0);
        s.aspheric[k] = number(1);
      } else if (key == "CIR") {
        DraftSurface& s = current();
        std::size_t k = 1;
        bool obscuration = false;
        while (k < words.size()) {
          double v = 0;
          if (parse_number(words[k], v)) break;
          const std::string q = upper(words[k]);
          if (q == "HOL") throw Error(at, "CIR HOL is a hole in the surface, which polyopt cannot import");
          obscuration = obscuration || q == "OBS";
          ++k;
        }
        // CIR OBS r: a centred opaque disc of radius r; CIR r: the clear aperture.
        (obscuration ? s.obscuration : s.semi_diameter) = number(k);
      } else if (key == "EPD") {
        entrance_pupil_diameter = number(1);
      } else if (key == "FNO") {
        d.f_number = number(1);
      } else if (key == "WL") {
        for (std::size_t k = 1; k < words.size(); ++k) wavelengths.push_back(number(k));
      } else if (key == "REF") {
        reference = whole_number(number(1), "REF", at);
      } else if (key == "YAN" || key == "XAN" || key == "YIM" || key == "XIM" || key == "YOB" || key == "XOB") {
        auto& list = key[1] == 'A' ? field_angles : key[1] == 'I' ? image_heights : object_heights;
        for (std::size_t k = 1; k < words.size(); ++k) list.push_back(std::abs(number(k)));
      } else {
        // Titles, run and display commands, and anything else that is not a lens record.
        d.skipped.insert(key);
      }
    }
  }
  if (std::isnan(object_thickness)) throw Error(where, "no object record (SO)");
  // Lengths in mm.
  for (DraftSurface& s : d.surfaces) {
    s.radius *= unit;
    s.thickness *= unit;
    s.semi_diameter *= unit;
    s.obscuration *= unit;
    for (std::size_t k = 0; k < s.aspheric.size(); ++k)
      s.aspheric[k] *= std::pow(unit, -3.0 - 2.0 * static_cast<double>(k));
    while (!s.aspheric.empty() && s.aspheric.back() == 0.0) s.aspheric.pop_back();
  }
  if (object_thickness >= 1e10) {
    d.object_at_infinity = true;
  } else {
    d.object_at_infinity = false;
    d.object_distance_mm = object_thickness * unit;
    if (!(d.object_distance_mm > 0))
      throw Error(where, fmt::format("SO: the object distance must be > 0, got {}", object_thickness));
  }
  if (!wavelengths.empty()) {
    // Code V's reference wavelength is REF (default: the first).
    const std::size_t r = reference >= 1 && static_cast<std::size_t>(reference) <= wavelengths.size()
                              ? static_cast<std::size_t>(reference - 1)
                              : 0;
    d.wavelength_nm = wavelengths[r];
  }
  if (entrance_pupil_diameter > 0) d.entrance_pupil_semi_diameter = entrance_pupil_diameter * unit / 2;
  auto largest = [](const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); };
  if (largest(field_angles) > 0 && d.object_at_infinity)
    d.field_angle_deg = largest(field_angles);
  else if (largest(image_heights) > 0)
    d.image_height_mm = largest(image_heights) * unit;
  else if (largest(object_heights) > 0 && !d.object_at_infinity)
    d.object_height_mm = largest(object_heights) * unit;
  // The last S record's thickness is the distance to the image (SI).
  if (!have_image) d.notes.push_back("the file has no image surface (SI): the image is after the last thickness");
  d.name = "";
  for (std::size_t p = text.find('\''); p != std::string::npos;) {
    const auto q = text.find('\'', p + 1);
    if (q != std::string::npos) d.name = text.substr(p + 1, q - p - 1);
    break;
  }
  return finish_draft(std::move(d));
}

}  // namespace polyopt
