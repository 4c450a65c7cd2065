// Zemax .zmx import (src/compile/import/zemax.cpp): the records, units and encodings of the
// format, against prescriptions written here and against the real files of
// ../shared/data/lens-files (their focal lengths as the files and their sources state them).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "base/atomic_file.h"
#include "base/error.h"
#include "compile/import/lens_import.h"
#include "compile/prescription.h"
#include "optics/agf_catalog.h"
#include "optics/paraxial.h"

namespace {

using namespace polyopt;

/// A plano-convex N-BK7 singlet behind a flat stop, in the file's UNIT (values in mm / scale).
std::string singlet_zmx(const std::string& unit = "MM", double scale = 1.0, const std::string& extra_surface = "") {
  auto v = [scale](double mm) { return std::to_string(mm / scale); };
  return "VERS 140730 195 26155\nMODE SEQ\nNAME Test singlet\nUNIT " + unit + " X W X CM MR CPMM\nENPD " + v(12.5) +
         "\nGCAT SCHOTT OHARA\nFTYP 0 0 1 1 0 0 0\nYFLN 0 5 0\n"
         "WAVM 1 0.5875618 1\nPWAV 1\n"
         "SURF 0\n  TYPE STANDARD\n  CURV 0.0 0 0 0 0 \"\"\n  DISZ INFINITY\n"
         "SURF 1\n  STOP\n  TYPE STANDARD\n  CURV 0.0\n  DISZ " +
         v(5) + "\n  DIAM " + v(6.25) +
         " 1 0 0 1 \"\"\n"
         "SURF 2\n  TYPE STANDARD\n  CURV " +
         std::to_string(scale / 25.75) + "\n  DISZ " + v(5.34) + "\n  GLAS N-BK7 0 0 1.5168 64.17\n  DIAM " + v(12.7) +
         " 1 0 0 1 \"\"\n" + extra_surface + "SURF 3\n  TYPE STANDARD\n  CURV 0.0\n  DISZ " + v(46.3) + "\n  DIAM " +
         v(12.7) +
         "\n"
         "SURF 4\n  TYPE STANDARD\n  CURV 0.0\n  DISZ 0\n";
}

Lens imported(const std::string& text, const std::string& where = "t.zmx") {
  return parse_lens(import_zemax(text, where).prescription.dump(), where);
}

std::string error_of(const std::string& text) {
  try {
    (void)imported(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

double efl(const Lens& lens) { return paraxial(lens, lens.wavelength_nm).y.efl; }

std::string utf16le(const std::string& ascii) {
  std::string out = "\xFF\xFE";
  for (char c : ascii) {
    out += c;
    out += '\0';
  }
  return out;
}

std::string shared_file(const std::string& name) {
  return std::string(POLYOPT_SOURCE_DIR) + "/../shared/data/lens-files/" + name;
}

}  // namespace

TEST_CASE("zmx: surfaces, glass, stop, pupil and field of a singlet", "[import]") {
  const Lens lens = imported(singlet_zmx());
  REQUIRE(lens.surfaces.size() == 3);
  CHECK(lens.name == "Test singlet");
  CHECK(lens.object_at_infinity);
  CHECK(lens.wavelength_nm == 587.5618);
  CHECK(lens.surfaces[0].stop);
  CHECK(lens.surfaces[0].semi_diameter == Approx(6.25));
  CHECK(lens.surfaces[1].radius == Approx(25.75));
  CHECK(lens.surfaces[1].thickness == Approx(5.34));
  CHECK(lens.surfaces[1].material.name() == "N-BK7");
  CHECK(lens.surfaces[1].material.maker() == "SCHOTT");
  CHECK(lens.surfaces[2].material.is_air());
  CHECK(lens.surfaces[2].thickness == Approx(46.3));
  // Lensmaker: f = R / (n - 1) for a plano-convex lens, at the d line.
  CHECK(efl(lens) == Approx(25.75 / (lens.surfaces[1].material.get_index(587.5618) - 1)).epsilon(0.01));
  // The sensor's half-diagonal is the image height of the 5 degree field.
  CHECK(std::hypot(lens.sensor_width_mm, lens.sensor_height_mm) / 2 == Approx(efl(lens) * std::tan(5 * M_PI / 180)));
}

TEST_CASE("zmx: UNIT scales every length, the same lens in mm, cm, inches and metres", "[import]") {
  const double f = efl(imported(singlet_zmx()));
  for (const auto& [unit, scale] : {std::pair<std::string, double>{"CM", 10.0}, {"IN", 25.4}, {"METER", 1000.0}}) {
    INFO(unit);
    const Lens lens = imported(singlet_zmx(unit, scale));
    CHECK(efl(lens) == Approx(f).epsilon(1e-5));
    CHECK(lens.surfaces[1].radius == Approx(25.75).epsilon(1e-5));
    CHECK(lens.surfaces[0].semi_diameter == Approx(6.25).epsilon(1e-5));
  }
}

TEST_CASE("zmx: the three encodings give the same lens", "[import]") {
  const std::string ascii = singlet_zmx();
  const auto reference = import_zemax(ascii, "t.zmx").prescription;
  CHECK(import_zemax(utf16le(ascii), "t.zmx").prescription == reference);
  // ISO-8859-1: the name's diameter sign is one byte, 0xD8, read as U+00D8.
  std::string latin = ascii;
  latin.replace(latin.find("Test singlet"), 12,
                "Test \xD8"
                "25");
  CHECK(import_zemax(latin, "t.zmx").prescription["name"] ==
        "Test \xC3\x98"
        "25");
  CHECK(import_zemax(utf16le(ascii), "t.zmx").prescription["surfaces"] == reference["surfaces"]);
}

TEST_CASE("zmx: even aspheres, conics, mirrors, model glasses and finite objects", "[import]") {
  std::string text = singlet_zmx();
  // An even asphere in cm: A4 (PARM 2) is in cm^-3, 1e-3 cm^-3 = 1e-6 mm^-3.
  const std::string asphere = "SURF 2\n  TYPE EVENASPH\n  CURV " + std::to_string(10 / 25.75) +
                              "\n  PARM 1 0\n  PARM 2 1e-3\n  PARM 3 0\n  CONI -0.5\n  DISZ 0.534\n"
                              "  GLAS ___BLANK 1 0 1.5168 64.17 0 0 0 0 0 0\n  DIAM 1.27 1 0 0 1 \"\"\n";
  std::string cm = singlet_zmx("CM", 10.0);
  const auto from = cm.find("SURF 2"), to = cm.find("SURF 3");
  cm.replace(from, to - from, asphere);
  const Lens lens = imported(cm);
  CHECK(lens.surfaces[1].conic == -0.5);
  REQUIRE(lens.surfaces[1].aspheric.size() == 1);
  CHECK(lens.surfaces[1].aspheric[0] == Approx(1e-6));
  CHECK(lens.surfaces[1].material.nd() == Approx(1.5168));
  CHECK(lens.surfaces[1].material.vd() == Approx(64.17));

  // A finite object distance.
  text.replace(text.find("DISZ INFINITY"), 13, "DISZ 1000");
  const Lens near = imported(text);
  CHECK_FALSE(near.object_at_infinity);
  CHECK(near.object_distance_mm == 1000);

  // A concave mirror behind the stop: the thickness after it is negative, the medium stays air.
  const std::string mirror =
      "VERS 1\nMODE SEQ\nUNIT MM\nENPD 20\nSURF 0\n  DISZ INFINITY\nSURF 1\n  STOP\n  CURV 0\n  DISZ 100\n  DIAM 10\n"
      "SURF 2\n  CURV -0.005\n  DISZ -100\n  GLAS MIRROR 0 0 1.5 40\n  CONI -1\n  DIAM 12\nSURF 3\n  CURV 0\n  DISZ "
      "0\n";
  const Lens m = imported(mirror);
  CHECK(m.surfaces[1].reflect);
  CHECK(m.surfaces[1].material.is_air());
  CHECK(m.surfaces[1].thickness == -100);
  CHECK(std::abs(efl(m)) == Approx(100));  // f = R / 2
}

TEST_CASE("zmx: records with an optical meaning polyopt lacks are refused with the line", "[import]") {
  const std::string s = singlet_zmx();
  auto with = [&](const std::string& after, const std::string& line) {
    std::string t = s;
    t.insert(t.find('\n', t.find(after)) + 1, line + "\n");
    return t;
  };
  // SURF 2 opens on line 21; a record inserted after it is line 22.
  CHECK(error_of(with("SURF 2", "  TYPE COORDBRK")) ==
        "t.zmx:22: TYPE COORDBRK is a coordinate break (tilt or decentre), which polyopt cannot import");
  CHECK(error_of(with("SURF 2", "  TYPE TOROIDAL")) ==
        "t.zmx:22: TYPE TOROIDAL is a toroidal surface, which polyopt cannot import");
  CHECK(error_of(with("SURF 2", "  TYPE DGRATING")) ==
        "t.zmx:22: TYPE DGRATING is a diffraction grating, which polyopt cannot import");
  CHECK(error_of(with("SURF 2", "  SCBD 1 0.5 0 0 0 0")) ==
        "t.zmx:22: SCBD is a tilt or decentre of the surface, which polyopt cannot import");
  CHECK(error_of(with("SURF 2", "  PARM 1 0.01")) ==
        "t.zmx:22: PARM 1 = 0.01 is an r^2 term of an even asphere, which polyopt's aspheres (from r^4) do not have");
  std::string nsc = s;
  nsc.replace(nsc.find("MODE SEQ"), 8, "MODE NSC");
  CHECK(error_of(nsc) == "t.zmx:2: MODE NSC: non-sequential files cannot be imported (only MODE SEQ)");
  std::string unknown_glass = s;
  unknown_glass.replace(unknown_glass.find("GLAS N-BK7 0 0 1.5168 64.17"), 27, "GLAS N-BK77");
  CHECK(
      error_of(unknown_glass) ==
      "t.zmx:25: glass 'N-BK77' is in none of the catalogues (GCAT SCHOTT OHARA) nor in polyopt's built-in catalogue; "
      "SCHOTT.agf, OHARA.agf not found in . (the file's directory, --glass-catalog-dir, POLYOPT_AGF_PATH) (did you "
      "mean 'N-BK7', 'N-BK7HT', 'N-BK10'?)");
  std::string bad_number = s;
  bad_number.replace(bad_number.find("DISZ 5.34"), 9, "DISZ 5,34");
  CHECK(error_of(bad_number) == "t.zmx:24: DISZ: '5,340000' is not a number");
  std::string bad_unit = s;
  bad_unit.replace(bad_unit.find("UNIT MM"), 7, "UNIT FT");
  CHECK(error_of(bad_unit) == "t.zmx:4: UNIT 'FT' is not one of MM, CM, IN, METER");
  // Records without optical meaning are skipped, and said to be.
  const auto notes = import_zemax(with("SURF 2", "  HIDE 0 0 0 0 0 0 0 0 0 0"), "t.zmx").notes;
  CHECK(notes.back() == "skipped records without optical meaning here: HIDE VERS");
}

TEST_CASE("zmx: OBSC 0 R and CLAP with an inner radius are central obscurations; rings are refused", "[import]") {
  auto with = [](const std::string& text, const std::string& line) {
    std::string t = text;
    t.insert(t.find('\n', t.find("SURF 2")) + 1, line + "\n");
    return t;
  };
  // In mm and in cm: the obscuration is a length like the others.
  const Lens mm = imported(with(singlet_zmx(), "  OBSC 0 3"));
  CHECK(mm.surfaces[1].obscuration == Approx(3));
  CHECK(mm.surfaces[0].obscuration == 0);
  CHECK(mm.surfaces[1].semi_diameter == Approx(12.7));
  const Lens cm = imported(with(singlet_zmx("CM", 10.0), "  OBSC 0 0.3"));
  CHECK(cm.surfaces[1].obscuration == Approx(3));
  // CLAP r1 r2 is clear between the radii: r1 the obscuration, r2 the rim.
  const Lens annulus = imported(with(singlet_zmx(), "  CLAP 2.5 6 0"));
  CHECK(annulus.surfaces[1].obscuration == Approx(2.5));
  CHECK(annulus.surfaces[1].semi_diameter == Approx(6));
  // The JSON says it.
  const auto json = import_zemax(with(singlet_zmx(), "  OBSC 0 3"), "t.zmx").prescription;
  CHECK(json["surfaces"][1]["obscuration"].get<double>() == Approx(3));
  CHECK_FALSE(json["surfaces"][0].contains("obscuration"));
  // What polyopt cannot represent, with the line.
  CHECK(error_of(with(singlet_zmx(), "  OBSC 1 3")) ==
        "t.zmx:22: OBSC with a minimum radius of 1 is a ring-shaped obscuration, which polyopt cannot import (a "
        "centred disc, OBSC 0 R, it can)");
  CHECK(error_of(with(singlet_zmx(), "  OBSC 0 0")) == "t.zmx:22: OBSC: the obscuration's radius must be > 0, got 0");
  CHECK(error_of(with(singlet_zmx(), "  OBDC 0.5 0")) ==
        "t.zmx:22: OBDC is a decentred aperture or obscuration, which polyopt cannot import");
  CHECK(imported(with(with(singlet_zmx(), "  OBSC 0 3"), "  OBDC 0 0")).surfaces[1].obscuration == Approx(3));
  CHECK(error_of(with(singlet_zmx(), "  OBSC 0 20")) ==
        "t.zmx: line 21 (SURF 2): the central obscuration's radius 20 mm is not below the surface's semi-diameter "
        "12.7 mm: it would block the whole aperture");
}

TEST_CASE("zmx: GCAT catalogues are loaded from NAME.agf next to the file and in the catalogue directories",
          "[import][agf]") {
  namespace fs = std::filesystem;
  char name[] = "/tmp/polyopt_gcat_XXXXXX";
  REQUIRE(::mkdtemp(name) != nullptr);
  const fs::path dir = name;
  fs::create_directories(dir / "cats");
  // A one-glass catalogue MYCAT: MYG1, n = 1.7 without dispersion (AGF formula 1, Schott).
  const std::string agf = "NM MYG1 1 0 1.700000 50.0 0 0\nCD 2.89 0 0 0 0 0\nLD 0.3 2.5\n";
  std::string zmx = singlet_zmx();
  zmx.replace(zmx.find("GCAT SCHOTT OHARA"), 17, "GCAT MYCAT SCHOTT");
  zmx.replace(zmx.find("GLAS N-BK7 0 0 1.5168 64.17"), 27, "GLAS MYG1");
  const std::string where = (dir / "lens.zmx").string();
  auto import_here = [&]() { return import_zemax(zmx, where); };
  OpticalMaterial::clear_user_catalogues();
  clear_glass_catalog_dirs();
  ::unsetenv("POLYOPT_AGF_PATH");
  auto check_found = [&](const fs::path& agf_file) {
    const ImportedLens imp = import_here();
    const std::string expected = fs::absolute(agf_file).lexically_normal().string();
    REQUIRE(imp.prescription.contains("glass_catalogs"));
    CHECK(imp.prescription["glass_catalogs"] == nlohmann::ordered_json::array({expected}));
    CHECK(imp.prescription["surfaces"][1]["material"] == "MYCAT:MYG1");
    REQUIRE(imp.warnings.size() == 1);
    CHECK(imp.warnings[0].rfind(
              "GCAT (line 6) MYCAT SCHOTT: loaded MYCAT from " + expected + "; no SCHOTT catalogue in ", 0) == 0);
    // The prescription loads its catalogue itself, wherever it is read from.
    OpticalMaterial::clear_user_catalogues();
    const Lens lens = parse_lens(imp.prescription.dump(), "elsewhere/lens.json");
    CHECK(lens.surfaces[1].material.get_index(550) == Approx(1.7));
    OpticalMaterial::clear_user_catalogues();
  };
  SECTION("next to the file, the name in any case") {
    write_file_atomically((dir / "mycat.AGF").string(), agf);
    check_found(dir / "mycat.AGF");
  }
  SECTION("in a --glass-catalog-dir directory") {
    write_file_atomically((dir / "cats" / "MYCAT.agf").string(), agf);
    add_glass_catalog_dir((dir / "cats").string());
    check_found(dir / "cats" / "MYCAT.agf");
    clear_glass_catalog_dirs();
  }
  SECTION("in a POLYOPT_AGF_PATH directory") {
    write_file_atomically((dir / "cats" / "MyCat.agf").string(), agf);
    ::setenv("POLYOPT_AGF_PATH", ("/nonexistent::" + (dir / "cats").string()).c_str(), 1);
    CHECK(glass_catalog_dirs() == std::vector<std::string>{"/nonexistent", (dir / "cats").string()});
    check_found(dir / "cats" / "MyCat.agf");
    ::unsetenv("POLYOPT_AGF_PATH");
  }
  SECTION("found nowhere: the glass's error names the catalogues and where they were looked for") {
    add_glass_catalog_dir((dir / "cats").string());
    CHECK_THROWS_WITH(import_here(),
                      Catch::StartsWith(where +
                                        ":25: glass 'MYG1' is in none of the catalogues (GCAT MYCAT SCHOTT) "
                                        "nor in polyopt's built-in catalogue; MYCAT.agf, SCHOTT.agf not found in " +
                                        dir.string() + ", " + (dir / "cats").string() +
                                        " (the file's directory, --glass-catalog-dir, POLYOPT_AGF_PATH)"));
    clear_glass_catalog_dirs();
  }
  SECTION("found nowhere, but the built-in catalogue has the glass: fine, and said") {
    const ImportedLens imp = import_zemax(singlet_zmx(), where);
    CHECK_FALSE(imp.prescription.contains("glass_catalogs"));
    CHECK(imp.prescription["surfaces"][1]["material"] == "SCHOTT:N-BK7");
    REQUIRE(imp.warnings.size() == 1);
    CHECK(imp.warnings[0] == "GCAT (line 6) SCHOTT OHARA: no SCHOTT, OHARA catalogue in " + dir.string() +
                                 ": their glasses are looked up in polyopt's built-in catalogue");
  }
  OpticalMaterial::clear_user_catalogues();
  std::error_code ignored;
  fs::remove_all(dir, ignored);
}

TEST_CASE("zmx: a curved stop is the rim that limits the axial beam", "[import]") {
  // The stop on the lens's front surface (in a Thorlabs asphere's file, for example).
  std::string s = singlet_zmx();
  s.erase(s.find("  STOP\n"), 7);
  s.insert(s.find("  TYPE STANDARD\n  CURV " + std::to_string(1 / 25.75)), "  STOP\n");
  const Lens lens = imported(s);
  CHECK_FALSE(lens.surfaces[0].stop);
  CHECK_FALSE(lens.surfaces[1].stop);
  CHECK(aperture_stop(lens) == 0);  // the flat 6.25 mm rim still limits the beam
}

TEST_CASE("zmx: the real files import, with the focal lengths they state", "[import]") {
  if (!std::filesystem::exists(shared_file("zemax"))) {
    WARN("../shared/data/lens-files is not beside the repository: the real files are not tested");
    return;
  }
  struct Case {
    const char* file;
    double efl_mm, tolerance;  // the stated focal length and how closely the file's data give it
  };
  // US 583,336 ex. 2: the file's EFLY operand targets 49.4 mm; optiland's f/1.5 asphere: ENPD 15
  // at f/1.5 (its DBDT record: 22.5 mm); Thorlabs AL1815: f = 15 mm (its NAME).
  for (const Case& c :
       {Case{"zemax/US00583336-2-scaled.zmx", 49.4, 0.002}, Case{"zemax/optiland-lens2.zmx", 22.5, 0.001},
        Case{"zemax/optiland-lens_thorlabs_iso_8859_1.zmx", 15.0, 0.001}}) {
    INFO(c.file);
    const Lens lens = load_lens(shared_file(c.file));
    CHECK(efl(lens) == Approx(c.efl_mm).epsilon(c.tolerance));
  }
  const Lens thorlabs = load_lens(shared_file("zemax/optiland-lens_thorlabs_iso_8859_1.zmx"));
  CHECK(thorlabs.name.find("\xC3\x98"
                           "18 mm") != std::string::npos);  // ISO-8859-1 decoded
  CHECK(thorlabs.surfaces[0].aspheric.size() == 7);
  CHECK(thorlabs.wavelength_nm == 780);
  const Lens two_mirror = load_lens(shared_file("zemax/HoO-V2C18Ex03.zmx"));
  CHECK(two_mirror.surfaces[1].reflect);
  CHECK(two_mirror.surfaces[2].reflect);
}
