// What the importers share: a lens as read from a file, before polyopt's prescription rules are
// applied, and the step that completes it the way lens-design programs do (semi-diameters from
// the pupil and field where the file gives none, the image plane at the paraxial focus where the
// file has no image distance, the sensor from the field) and writes the JSON prescription.
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "base/text_encoding.h"  // split_words
#include "compile/import/lens_import.h"

namespace polyopt {

struct DraftSurface {
  double radius = 0;         ///< mm, 0 = flat
  double thickness = 0;      ///< mm to the next vertex
  double semi_diameter = 0;  ///< mm; 0 = not given in the file
  double obscuration = 0;    ///< mm, radius of a centred opaque disc; 0 = none
  double conic = 0;
  std::vector<double> aspheric;  ///< A4, A6, ...
  bool reflect = false;
  nlohmann::ordered_json material = "air";  ///< the medium after the surface, as in a prescription
  std::string origin;                       ///< "line 12 (SURF 3)", for the surface's comment
};

struct LensDraft {
  std::string where;   ///< the file, for messages
  std::string format;  ///< "Zemax .zmx", ...
  std::string name;
  std::vector<std::string> notes;
  double wavelength_nm = 550;
  bool object_at_infinity = true;
  double object_distance_mm = 0;
  std::vector<DraftSurface> surfaces;
  int marked_stop = -1;  ///< the file's stop, -1 = none marked
  double entrance_pupil_semi_diameter = NAN;
  double f_number = NAN;                    ///< used when no entrance pupil is given
  double field_angle_deg = NAN;             ///< the largest field: an angle (object at infinity),
  double image_height_mm = NAN;             ///< or an image height,
  double object_height_mm = NAN;            ///< or an object height
  bool image_distance_given = true;         ///< false: put the image plane at the paraxial focus
  std::set<std::string> skipped;            ///< records skipped as having no optical meaning here
  std::vector<std::string> glass_catalogs;  ///< AGF files the file's catalogue names were found as
  std::vector<std::string> warnings;        ///< for the user (ImportedLens::warnings)
};

/// Completes the draft and writes the prescription. Throws Error(where, ...) when the draft
/// cannot become a lens (no surfaces, no semi-diameters and no pupil to derive them from).
ImportedLens finish_draft(LensDraft draft);

/// A catalogue glass for a name read from a file: `makers` first (in order), then polyopt's
/// built-in catalogue; `ignore_hyphens` matches Code V's "NBK7" to "N-BK7". Returns the
/// qualified name ("SCHOTT:N-BK7"), or "" when there is none.
std::string find_catalogue_glass(const std::string& name, const std::vector<std::string>& makers, bool ignore_hyphens);

/// The glasses nearest to `name`, as " (did you mean ...?)", or "".
std::string glass_suggestion(const std::string& name);

/// Parses a whole word as a finite number; false when it is not one.
bool parse_number(const std::string& word, double& value);
std::string upper(std::string s);
/// A count or index read as a number: throws Error(where, ...) unless it is a whole number
/// of at most a billion (a cast of a larger double to int is undefined).
int whole_number(double value, const std::string& what, const std::string& where);

}  // namespace polyopt
