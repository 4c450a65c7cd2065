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
/// Reads and parses the lens file at `path` ("-" = standard input): a JSON prescription, or a
/// Zemax .zmx, Code V .seq or pbrt .dat file imported on the way (compile/import/lens_import.h),
/// by `format` ("json", "zmx", "seq", "pbrt") or, when empty, by the extension.
Lens load_lens(const std::string& path, const std::string& format = "");
/// Checks the geometry of a lens built in code (the loader calls this too); `where` prefixes
/// the messages. Throws Error naming the surface.
void check_lens_geometry(const Lens& lens, const std::string& where);
/// Sag of a surface at (x, y), as in docs/conventions.md (transfer::sag of the tracer); NaN
/// outside the surface's domain and on its edge, where the slope is infinite.
double surface_sag(const Surface& surface, double x, double y);

/// The lens as seen from the image side (surfaces reversed, z mirrored), for reverse tracing:
/// its first surface is the image plane, image_distance_mm before the last vertex.
Lens reversed_lens(const Lens& lens, double image_distance_mm);

}  // namespace polyopt
