// pbrt's lens tables (the .dat files of its realistic camera): one row per interface, object
// side first, four columns: curvature radius (mm), thickness to the next interface (mm), index of
// refraction of the medium after it, aperture diameter (mm); a row with radius 0 and index 0 is
// the aperture stop. '#' starts a comment. The last thickness is where pbrt puts the film after
// focusing, so the image plane goes to the paraxial focus.
#include <fmt/format.h>

#include <cmath>

#include "base/error.h"
#include "compile/import/lens_draft.h"

namespace polyopt {

ImportedLens import_pbrt(const std::string& bytes, const std::string& where) {
  const std::string text = decode_text(bytes);
  LensDraft d;
  d.where = where;
  d.format = "pbrt lens table";
  d.wavelength_nm = 587.56;
  d.image_distance_given = false;
  const std::vector<std::string> lines = split_lines(text);
  for (std::size_t line_number = 1; line_number <= lines.size(); ++line_number) {
    std::string line = lines[line_number - 1];
    if (const auto hash = line.find('#'); hash != std::string::npos) {
      if (d.name.empty() && d.surfaces.empty()) {
        const auto words = split_words(line.substr(hash + 1));
        std::string title;
        for (const auto& w : words) title += (title.empty() ? "" : " ") + w;
        d.name = title;
      }
      line.resize(hash);
    }
    const auto words = split_words(line);
    if (words.empty()) continue;
    const std::string at = fmt::format("{}:{}", where, line_number);
    if (words.size() != 4)
      throw Error(at, fmt::format("a lens row has 4 columns (radius, thickness, index, aperture diameter), got {}",
                                  words.size()));
    double v[4];
    static const char* names[] = {"radius", "thickness", "index", "aperture diameter"};
    for (int k = 0; k < 4; ++k)
      if (!parse_number(words[k], v[k])) throw Error(at, fmt::format("{} '{}' is not a number", names[k], words[k]));
    if (!(v[3] > 0)) throw Error(at, fmt::format("the aperture diameter must be > 0, got {} mm", v[3]));
    if (v[2] != 0.0 && !(v[2] >= 1.0 && v[2] < 5.0))
      throw Error(at, fmt::format("the index must be 0 (the stop) or between 1 and 5, got {}", v[2]));
    if (v[2] == 0.0 && v[0] != 0.0)
      throw Error(at, fmt::format("index 0 marks the stop, which is flat, but the radius is {} mm", v[0]));
    DraftSurface s;
    s.origin = fmt::format("line {}", line_number);
    s.radius = v[0];
    s.thickness = v[1];
    s.semi_diameter = v[3] / 2;
    if (v[2] == 0.0) {
      if (d.marked_stop >= 0)
        throw Error(at, fmt::format("a second stop (index 0); the first is on line {}",
                                    d.surfaces[static_cast<std::size_t>(d.marked_stop)].origin.substr(5)));
      d.marked_stop = static_cast<int>(d.surfaces.size());
      s.material = "air";
    } else if (v[2] == 1.0) {
      s.material = "air";
    } else {
      s.material = {{"n", v[2]}};
    }
    d.surfaces.push_back(s);
  }
  if (d.surfaces.empty()) throw Error(where, "no lens rows (radius, thickness, index, aperture diameter)");
  // pbrt's lens files are camera lenses for its default 35 mm film.
  d.image_height_mm = std::hypot(18.0, 12.0);
  d.notes.push_back("the sensor is 35 mm film (36 x 24 mm), pbrt's default");
  return finish_draft(std::move(d));
}

}  // namespace polyopt
