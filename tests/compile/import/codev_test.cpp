// Code V .seq import (src/compile/import/codev.cpp): curvature and radius modes, DIM, glass
// names and codes, ASP, CIR, STO, REFL, refusals with the line, and the real files of
// ../shared/data/lens-files.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <string>

#include "base/error.h"
#include "compile/import/lens_import.h"
#include "compile/prescription.h"
#include "optics/paraxial.h"

namespace {

using namespace polyopt;

Lens imported(const std::string& text) { return parse_lens(import_codev(text, "t.seq").prescription.dump(), "t.seq"); }

std::string error_of(const std::string& text) {
  try {
    (void)imported(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

double efl(const Lens& lens) { return paraxial(lens, lens.wavelength_nm).y.efl; }

// A landscape-type lens: a stop 5 mm before an N-BK7 meniscus (radii -50 and -25.8 mm).
const std::string kCurvatureMode =
    "TIT 'meniscus'\nDIM M\nWL 587.56\nEPD 10\nYAN 0 10\nSO 0 1e11\nS 0 5\nSTO\nCIR 5\n"
    "S -0.02 3 NBK7_SCHOTT ! front\nCIR 12\nS -0.03875969 95\nCIR 12\nSI 0 0\n";

}  // namespace

TEST_CASE("seq: curvature mode (the default) and radius mode (RDM) give the same lens", "[import]") {
  const Lens c = imported(kCurvatureMode);
  REQUIRE(c.surfaces.size() == 3);
  CHECK(c.name == "meniscus");
  CHECK(c.surfaces[0].stop);
  CHECK(c.surfaces[0].semi_diameter == 5);
  CHECK(c.surfaces[1].radius == Approx(-50));
  CHECK(c.surfaces[1].material.name() == "N-BK7");
  CHECK(c.surfaces[2].radius == Approx(-25.8));
  CHECK(c.surfaces[2].thickness == 95);
  CHECK(c.wavelength_nm == 587.56);
  const Lens r = imported(
      "RDM Y\nTIT 'meniscus'\nDIM M\nWL 587.56\nEPD 10\nYAN 0 10\nSO 0 1e11\nS 0 5\nSTO\nCIR 5\n"
      "S -50 3 NBK7_SCHOTT\nCIR 12\nS -25.8 95\nCIR 12\nSI 0 0\n");
  CHECK(efl(r) == Approx(efl(c)).epsilon(1e-6));
  // Thick lens in air: power = p1 + p2 - (t / n) p1 p2, p1 = (n - 1) / R1, p2 = (1 - n) / R2.
  const double n = c.surfaces[1].material.get_index(587.56);
  const double p1 = (n - 1) / -50.0, p2 = (1 - n) / c.surfaces[2].radius;
  CHECK(efl(c) == Approx(1 / (p1 + p2 - 3 / n * p1 * p2)).epsilon(1e-9));
}

TEST_CASE("seq: DIM scales lengths; glass codes, aspheres, mirrors and finite objects", "[import]") {
  std::string inches = kCurvatureMode;
  inches.replace(inches.find("DIM M"), 5, "DIM I");
  const Lens i = imported(inches);
  CHECK(efl(i) == Approx(25.4 * efl(imported(kCurvatureMode))).epsilon(1e-6));
  CHECK(i.surfaces[0].semi_diameter == Approx(5 * 25.4));

  const Lens a = imported(
      "DIM M\nWL 587.6\nEPD 2\nSO 0 1e10\nS 0.1 1 500.700\nCIR EDG 0.9\nASP\nK -0.5\nA 1e-3\nB -2e-5\nS 0 8\nCIR 0.9\n"
      "SI 0 0\n");
  CHECK(a.surfaces[0].material.nd() == Approx(1.5));
  CHECK(a.surfaces[0].material.vd() == Approx(70));
  CHECK(a.surfaces[0].conic == -0.5);
  REQUIRE(a.surfaces[0].aspheric.size() == 2);
  CHECK(a.surfaces[0].aspheric[0] == 1e-3);
  CHECK(a.surfaces[0].aspheric[1] == -2e-5);
  CHECK(a.surfaces[0].semi_diameter == 0.9);
  // No stop marked: the rim that limits the axial beam (the first: both rims 0.9 mm, the beam
  // narrows after the first).
  CHECK(aperture_stop(a) == 0);

  const Lens m = imported("RDM\nEPD 20\nSO 0 1e10\nS 0 100\nSTO\nCIR 10\nS -200 -100 REFL\nCIR 12\nSI 0 0\n");
  CHECK(m.surfaces[1].reflect);
  CHECK(std::abs(efl(m)) == Approx(100));

  const Lens near = imported("EPD 5\nSO 0 250\nS 0.02 4 NBK7_SCHOTT\nS -0.02 40\nSI 0 0\n");
  CHECK_FALSE(near.object_at_infinity);
  CHECK(near.object_distance_mm == 250);
  CHECK(near.surfaces[0].semi_diameter > 2.5);  // estimated from the pupil and the field
}

TEST_CASE("seq: tilts, decentres, toroids, gratings and unknown glasses are refused with the line", "[import]") {
  auto with = [](const std::string& line) {
    std::string t = kCurvatureMode;
    t.insert(t.find("S -0.03875969"), line + "\n");
    return t;
  };
  // The inserted line is line 12.
  CHECK(error_of(with("ADE 5")) == "t.seq:12: ADE is a tilt about x, which polyopt cannot import");
  CHECK(error_of(with("YDE 0.1")) == "t.seq:12: YDE is a decentre along y, which polyopt cannot import");
  CHECK(error_of(with("YTO")) == "t.seq:12: YTO is a y toroid, which polyopt cannot import");
  CHECK(error_of(with("HOE")) == "t.seq:12: HOE is a holographic element, which polyopt cannot import");
  CHECK(error_of(with("CIR HOL 2")) == "t.seq:12: CIR HOL is a hole in the surface, which polyopt cannot import");
  CHECK(error_of(with("K abc")) == "t.seq:12: K: 'abc' is not a number");
  std::string glass = kCurvatureMode;
  glass.replace(glass.find("NBK7_SCHOTT"), 11, "NBK77_SCHOTT");
  CHECK(error_of(glass).rfind("t.seq:10: glass 'NBK77_SCHOTT' is not in polyopt's catalogue", 0) == 0);
  CHECK(error_of("S 0 5\n") == "t.seq:1: an S record before the object (SO)");
  CHECK(error_of("SO 0 1e10\nS 0 5\nSI 0 0\nS 0 1\n") == "t.seq:4: a surface after the image surface (SI)");
}

TEST_CASE("seq: CIR OBS is a central obscuration, in DIM's unit", "[import]") {
  std::string t = kCurvatureMode;
  t.insert(t.find("S -0.03875969"), "CIR OBS 2\n");  // on the front face, after its CIR 12
  const Lens lens = imported(t);
  CHECK(lens.surfaces[1].obscuration == Approx(2));
  CHECK(lens.surfaces[1].semi_diameter == Approx(12));
  CHECK(lens.surfaces[0].obscuration == 0);
  std::string cm = t;
  cm.replace(cm.find("DIM M"), 5, "DIM C");
  CHECK(imported(cm).surfaces[1].obscuration == Approx(20));
}

TEST_CASE("seq: the real files import, with the focal lengths of their sources", "[import]") {
  const std::string dir = std::string(POLYOPT_SOURCE_DIR) + "/../shared/data/lens-files/codev/";
  if (!std::filesystem::exists(dir)) {
    WARN("../shared/data/lens-files is not beside the repository: the real files are not tested");
    return;
  }
  // ray-optics' landscape lens is a 10 mm lens (its documentation's example).
  CHECK(efl(load_lens(dir + "landscape_lens.seq")) == Approx(10.0).epsilon(1e-4));
  const Lens mangin = load_lens(dir + "achroMangin_ok.seq");
  CHECK(mangin.surfaces[2].reflect);
  CHECK(mangin.surfaces[2].material.name() == "N-KZFS4");  // a mirror inside glass
  CHECK(mangin.surfaces[0].material.name() == "N-SSK2");
  const Lens asphere = load_lens(dir + "asp46.seq");
  CHECK(asphere.surfaces[0].aspheric.size() == 2);
  CHECK(asphere.surfaces[0].material.nd() == Approx(1.5));
  CHECK(load_lens(dir + "singlet.seq").object_distance_mm == 100);
}
