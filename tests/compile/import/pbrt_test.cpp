// pbrt lens table import (src/compile/import/pbrt.cpp): columns, the stop row, the image plane
// at the paraxial focus, and the errors with their lines.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "base/error.h"
#include "compile/import/lens_import.h"
#include "compile/prescription.h"
#include "optics/paraxial.h"

namespace {

using namespace polyopt;

Lens imported(const std::string& text) { return parse_lens(import_pbrt(text, "t.dat").prescription.dump(), "t.dat"); }

std::string error_of(const std::string& text) {
  try {
    (void)imported(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// A cemented doublet behind a stop, as a pbrt table: radius, thickness, index, diameter.
const std::string kDoublet =
    "# Test doublet\n# radius thickness n aperture\n0 5 0 12\n61.7 6 1.5168 25.4\n-44.2 2.5 1.6727 25.4\n"
    "-129.0 0 1 25.4\n";

}  // namespace

TEST_CASE("pbrt: rows become surfaces, the zero-radius zero-index row the stop", "[import]") {
  const Lens lens = imported(kDoublet);
  REQUIRE(lens.surfaces.size() == 4);
  CHECK(lens.name == "Test doublet");
  CHECK(lens.surfaces[0].stop);
  CHECK(lens.surfaces[0].semi_diameter == 6);
  CHECK(lens.surfaces[1].radius == 61.7);
  CHECK(lens.surfaces[1].semi_diameter == 12.7);
  CHECK(lens.surfaces[1].material.get_index(450) == 1.5168);  // pbrt's indices are constants
  CHECK(lens.surfaces[2].material.get_index(587.56) == 1.6727);
  CHECK(lens.surfaces[3].material.is_air());
  // The last thickness is pbrt's film distance, set when it focuses: here the paraxial focus.
  const ParaxialData p = paraxial(lens, lens.wavelength_nm);
  CHECK(lens.surfaces[3].thickness == Approx(p.y.bfl));
  CHECK(lens.surfaces[3].thickness > 0);
}

TEST_CASE("pbrt: malformed rows are refused with the line", "[import]") {
  CHECK(error_of("# t\n0 5 0 12\n61.7 6 1.5168\n") ==
        "t.dat:3: a lens row has 4 columns (radius, thickness, index, aperture diameter), got 3");
  CHECK(error_of("0 5 0 12\n61.7 six 1.5 25\n") == "t.dat:2: thickness 'six' is not a number");
  CHECK(error_of("0 5 0 12\n61.7 6 1.5 -25\n") == "t.dat:2: the aperture diameter must be > 0, got -25 mm");
  CHECK(error_of("0 5 0 12\n61.7 6 0.5 25\n") == "t.dat:2: the index must be 0 (the stop) or between 1 and 5, got 0.5");
  CHECK(error_of("0 5 0 12\n61.7 6 0 25\n") ==
        "t.dat:2: index 0 marks the stop, which is flat, but the radius is 61.7 mm");
  CHECK(error_of("0 5 0 12\n0 5 0 12\n50 5 1.5 25\n-50 0 1 25\n") ==
        "t.dat:2: a second stop (index 0); the first is on line 1");
  CHECK(error_of("# only comments\n") == "t.dat: no lens rows (radius, thickness, index, aperture diameter)");
}

TEST_CASE("pbrt: a table without a title is named after its file, without directory and extension", "[import]") {
  const std::string untitled = "0 5 0 12\n61.7 6 1.5168 25.4\n-44.2 2.5 1.6727 25.4\n-129.0 0 1 25.4\n";
  CHECK(import_pbrt(untitled, "lenses/wide.angle.dat").prescription.at("name") == "wide.angle");
  CHECK(import_pbrt(untitled, "doublet").prescription.at("name") == "doublet");
}
