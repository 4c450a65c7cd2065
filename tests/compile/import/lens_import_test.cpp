// The entry point of the importers (src/compile/import/lens_import.h): the choice of format by
// flag, extension and content.
#include <catch2/catch.hpp>

#include <string>

#include "base/error.h"
#include "compile/import/lens_import.h"

using namespace polyopt;

TEST_CASE("lens_format_of: the flag, then the extension, then for standard input the content", "[import]") {
  CHECK(lens_format_of("a.zmx", "", "") == LensFormat::zemax);
  CHECK(lens_format_of("a.ZMX", "", "") == LensFormat::zemax);
  CHECK(lens_format_of("a.seq", "", "") == LensFormat::codev);
  CHECK(lens_format_of("a.dat", "", "") == LensFormat::pbrt);
  CHECK(lens_format_of("a.json", "", "") == LensFormat::json);
  CHECK(lens_format_of("a.json", "seq", "") == LensFormat::codev);
  CHECK(lens_format_of("-", "", "  {\"name\": 1}") == LensFormat::json);
  CHECK(lens_format_of("-", "", "VERS 1\nMODE SEQ\n") == LensFormat::zemax);
  CHECK(lens_format_of("-", "", "\xFF\xFEV\0") == LensFormat::zemax);
  CHECK_THROWS_WITH(lens_format_of("-", "", "S 0 1\n"),
                    "<stdin>: cannot tell the format of standard input: give --format json, zmx, seq or pbrt");
  CHECK_THROWS_WITH(lens_format_of("a.zmx", "zemax", ""),
                    "--format: unknown format 'zemax': one of json, zmx, seq, pbrt (did you mean 'zmx'?)");
}
