// Lens files of other programs, imported into polyopt's prescription (lenses/README.md): Zemax
// sequential .zmx, Code V sequence .seq and pbrt lens tables .dat. Each importer reads the
// records that have a meaning in polyopt's model, refuses those that would change the optics in
// a way it cannot represent (tilts, decentres, coordinate breaks, gratings, ...) with the file,
// the line and what the record is, and skips, and lists, the rest (merit functions, tolerances,
// display settings).
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "base/text_encoding.h"

namespace polyopt {

enum class LensFormat { json, zemax, codev, pbrt };

/// The format named by `format` ("json", "zmx", "seq", "pbrt"; empty = from the extension of
/// `path`, or for "-" from the text itself). Throws Error for an unknown name or extension.
LensFormat lens_format_of(const std::string& path, const std::string& format, const std::string& text);
const char* format_name(LensFormat format);

struct ImportedLens {
  nlohmann::ordered_json prescription;  ///< the lens as polyopt's JSON prescription
  std::vector<std::string> notes;       ///< what was assumed, estimated or skipped
  std::vector<std::string> warnings;    ///< what the user should know: catalogues not found
};

/// Imports the bytes of a lens file; `where` names it in messages ("file:line: ...").
ImportedLens import_lens(const std::string& bytes, const std::string& where, LensFormat format);

/// A Zemax file's GCAT catalogues are looked for as NAME.agf (any case) in the directory of
/// `where` (when it names a file) and in glass_catalog_dirs() (optics/agf_catalog.h); those
/// found are loaded as with --glass-catalog and listed in the prescription's "glass_catalogs".
ImportedLens import_zemax(const std::string& bytes, const std::string& where);
ImportedLens import_codev(const std::string& bytes, const std::string& where);
ImportedLens import_pbrt(const std::string& bytes, const std::string& where);

}  // namespace polyopt
