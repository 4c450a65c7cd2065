#include "compile/import/lens_import.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "base/error.h"
#include "base/suggest.h"

namespace polyopt {
namespace {

std::string extension_of(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace

const char* format_name(LensFormat format) {
  switch (format) {
    case LensFormat::json: return "json";
    case LensFormat::zemax: return "zmx";
    case LensFormat::codev: return "seq";
    case LensFormat::pbrt: return "pbrt";
  }
  return "json";
}

LensFormat lens_format_of(const std::string& path, const std::string& format, const std::string& text) {
  const std::vector<std::string> names = {"json", "zmx", "seq", "pbrt"};
  if (!format.empty()) {
    if (format == "json") return LensFormat::json;
    if (format == "zmx") return LensFormat::zemax;
    if (format == "seq") return LensFormat::codev;
    if (format == "pbrt" || format == "dat") return LensFormat::pbrt;
    throw Error("--format",
                "unknown format '" + format + "': one of json, zmx, seq, pbrt" + did_you_mean(format, names));
  }
  const std::string ext = extension_of(path);
  if (ext == ".json") return LensFormat::json;
  if (ext == ".zmx") return LensFormat::zemax;
  if (ext == ".seq") return LensFormat::codev;
  if (ext == ".dat") return LensFormat::pbrt;
  if (path == "-") {
    // Standard input has no name: a JSON object, or the marks of a Zemax file.
    const auto first = text.find_first_not_of(" \t\r\n");
    if (first == std::string::npos || text[first] == '{') return LensFormat::json;
    if (text.size() >= 2 && static_cast<unsigned char>(text[0]) == 0xFF && static_cast<unsigned char>(text[1]) == 0xFE)
      return LensFormat::zemax;
    if (text.compare(first, 5, "VERS ") == 0 || text.compare(first, 5, "MODE ") == 0) return LensFormat::zemax;
    throw Error("<stdin>", "cannot tell the format of standard input: give --format json, zmx, seq or pbrt");
  }
  // Not a known extension: a prescription (the loader's own errors then say what is wrong).
  return LensFormat::json;
}

ImportedLens import_lens(const std::string& bytes, const std::string& where, LensFormat format) {
  switch (format) {
    case LensFormat::zemax: return import_zemax(bytes, where);
    case LensFormat::codev: return import_codev(bytes, where);
    case LensFormat::pbrt: return import_pbrt(bytes, where);
    case LensFormat::json: break;
  }
  throw Error(where, "a JSON prescription is not imported; it is read as it is");
}

}  // namespace polyopt
