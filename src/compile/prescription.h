// Lens prescriptions in JSON (lenses/README.md): loading, with errors that name the file, the
// JSON pointer and the offending value, and checks of the geometry (rims a surface can have,
// surfaces that cross inside their rims, a stop in glass, thicknesses against the direction of
// travel).
#pragma once

#include <string>

#include "optics/surface.h"

namespace polyopt {

/// Parses a prescription from `text`; `where` names it in error messages (usually the path).
Lens parse_lens(const std::string& text, const std::string& where);
/// Reads and parses the prescription file at `path`.
Lens load_lens(const std::string& path);
/// Checks the geometry of a lens built in code (the loader calls this too); `where` prefixes
/// the messages. Throws Error naming the surface.
void check_lens_geometry(const Lens& lens, const std::string& where);
/// Sag of a surface at (x, y), as in docs/conventions.md (transfer::sag of the tracer); NaN
/// outside the surface's domain and on its edge, where the slope is infinite.
double surface_sag(const Surface& surface, double x, double y);

}  // namespace polyopt
