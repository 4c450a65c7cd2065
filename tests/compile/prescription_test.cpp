// parse_lens from strings: every field of the format (lenses/README.md) lands in Lens/Surface,
// the defaults, the mirror thickness sign rules, and the error catalogue at library level (the
// whole text, with the file and JSON pointer as Error::where()).
#include "compile/prescription.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "base/error.h"
#include "optics/paraxial.h"

namespace {

using namespace polyopt;

/// The message parse_lens throws for `text`, or "" when it parses.
std::string error_of(const std::string& text) {
  try {
    parse_lens(text, "lens.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::string where_of(const std::string& text) {
  try {
    parse_lens(text, "lens.json");
  } catch (const Error& e) {
    return e.where();
  }
  return "";
}

std::string lens_json(const std::string& surfaces, const std::string& extra = "") {
  return R"({"name": "t", )" + extra + R"("surfaces": [)" + surfaces + "]}";
}

const std::string kStop = R"({"stop": true, "thickness": 5, "semi_diameter": 6.25})";
const std::string kFront = R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7})";
const std::string kBack = R"({"radius": 0, "thickness": 46.3, "material": "air", "semi_diameter": 12.7})";
std::string singlet(const std::string& front = kFront, const std::string& extra = "") {
  return lens_json(kStop + ", " + front + ", " + kBack, extra);
}

TEST_CASE("parse_lens reads every field of the format", "[prescription]") {
  const std::string text = R"({
    "name": "every field",
    "source": "constructed for this test",
    "focal_length_mm": 50,
    "focal_length_x_mm": 25,
    "f_number": 4,
    "wavelength_nm": 587.56,
    "object_distance_mm": 1000,
    "sensor": {"width_mm": 24, "height_mm": 16},
    "notes": "free text",
    "surfaces": [
      {"stop": true, "thickness": 2, "semi_diameter": 4, "comment": "the stop"},
      {"radius": 50, "thickness": 4, "material": "SCHOTT:N-BK7", "semi_diameter": 10, "conic": -0.5,
       "aspheric": [1e-6, -2e-9, 0, 0], "comment": "front"},
      {"radius": -80, "thickness": 2, "material": {"nd": 1.6, "vd": 40}, "semi_diameter": 10},
      {"radius": 0, "thickness": 5, "material": "air", "semi_diameter": 10},
      {"radius": 40, "thickness": 3, "material": {"n": 1.5}, "semi_diameter": 8, "cylindrical": "x"},
      {"thickness": 3, "material": "air", "semi_diameter": 8},
      {"radius": -40, "thickness": 3, "material": {"n": 1.5}, "semi_diameter": 8, "cylindrical": "Y", "reflect": false},
      {"radius": 0, "thickness": 50, "material": "air", "semi_diameter": 8}
    ]
  })";
  const Lens lens = parse_lens(text, "lens.json");
  CHECK(lens.name == "every field");
  CHECK(lens.source == "constructed for this test");
  CHECK(lens.focal_length_mm == 50);
  CHECK(lens.focal_length_x_mm == 25);
  CHECK(lens.wavelength_nm == 587.56);
  CHECK_FALSE(lens.object_at_infinity);
  CHECK(lens.object_distance_mm == 1000);
  CHECK(lens.sensor_width_mm == 24);
  CHECK(lens.sensor_height_mm == 16);
  REQUIRE(lens.surfaces.size() == 8);

  const Surface& stop = lens.surfaces[0];
  CHECK(stop.stop);
  CHECK_FALSE(stop.reflect);
  CHECK(stop.radius == 0);
  CHECK(stop.thickness == 2);
  CHECK(stop.semi_diameter == 4);
  CHECK(stop.material.is_air());

  const Surface& front = lens.surfaces[1];
  CHECK_FALSE(front.stop);
  CHECK(front.radius == 50);
  CHECK(front.curvature() == Approx(0.02));
  CHECK(front.thickness == 4);
  CHECK(front.semi_diameter == 10);
  CHECK(front.conic == -0.5);
  CHECK(front.aspheric == std::vector<double>{1e-6, -2e-9});  // trailing zeros dropped
  CHECK(front.profile == Profile::rotational);
  CHECK(front.material.name() == "N-BK7");
  CHECK(front.material.maker() == "SCHOTT");
  CHECK(front.material.formula() == DispersionFormula::sellmeier);
  CHECK(front.material.get_index(587.5618) == Approx(1.5168).margin(1e-6));

  const Surface& abbe = lens.surfaces[2];
  CHECK(abbe.radius == -80);
  CHECK(abbe.material.formula() == DispersionFormula::cauchy);
  CHECK(abbe.material.nd() == Approx(1.6).margin(1e-12));
  CHECK(abbe.material.vd() == Approx(40).margin(1e-9));
  CHECK(abbe.conic == 0);
  CHECK(abbe.aspheric.empty());

  CHECK(lens.surfaces[3].material.is_air());
  const Surface& cyl_x = lens.surfaces[4];
  CHECK(cyl_x.profile == Profile::cylindrical_x);
  CHECK(cyl_x.material.formula() == DispersionFormula::constant);
  CHECK(cyl_x.material.get_index(400) == 1.5);
  CHECK(cyl_x.material.get_index(700) == 1.5);
  CHECK(lens.surfaces[5].radius == 0);  // absent: flat
  CHECK(lens.surfaces[6].profile == Profile::cylindrical_y);
  CHECK_FALSE(lens.surfaces[6].reflect);
  CHECK(lens.surfaces[7].thickness == 50);
}

TEST_CASE("parse_lens reads a central obscuration; absent, there is none", "[prescription]") {
  const Lens lens = parse_lens(
      singlet(
          R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7, "obscuration": 4.5})"),
      "lens.json");
  CHECK(lens.surfaces[1].obscuration == 4.5);
  CHECK(lens.surfaces[0].obscuration == 0);
  CHECK(lens.surfaces[1].obscured(0, 4.49));
  CHECK_FALSE(lens.surfaces[1].obscured(0, 4.5));  // the disc's edge passes, as the rim's does
  CHECK_FALSE(lens.surfaces[0].obscured(0, 0));
  // 0 is allowed and means none.
  const Lens none =
      parse_lens(lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": 6.25, "obscuration": 0})"), "lens.json");
  CHECK_FALSE(none.surfaces[0].obscured(0, 0));
}

TEST_CASE("parse_lens defaults", "[prescription]") {
  const Lens lens = parse_lens(lens_json(kStop), "lens.json");
  CHECK(lens.name == "t");
  CHECK(lens.source.empty());
  CHECK(lens.wavelength_nm == 550);
  CHECK(lens.object_at_infinity);
  CHECK(lens.sensor_width_mm == 36);
  CHECK(lens.sensor_height_mm == 24);
  CHECK(lens.focal_length_mm == 0);
  CHECK(lens.focal_length_x_mm == 0);

  const Lens infinity = parse_lens(singlet(kFront, R"("object_distance_mm": "infinity", )"), "lens.json");
  CHECK(infinity.object_at_infinity);
  CHECK(infinity.surfaces[1].material.maker() == "SCHOTT");  // an unqualified name resolves
}

TEST_CASE("mirror thickness signs", "[prescription]") {
  const std::string stop = R"({"stop": true, "thickness": 50, "semi_diameter": 6})";
  const std::string mirror =
      R"({"radius": -200, "thickness": %T, "material": "air", "reflect": true, "semi_diameter": 12})";
  auto with = [](std::string s, const std::string& t) { return s.replace(s.find("%T"), 2, t); };

  SECTION("one mirror: negative is fine, positive is an error") {
    const Lens lens = parse_lens(lens_json(stop + ", " + with(mirror, "-50")), "lens.json");
    REQUIRE(lens.surfaces.size() == 2);
    CHECK(lens.surfaces[1].reflect);
    CHECK(lens.surfaces[1].thickness == -50);
    CHECK(error_of(lens_json(stop + ", " + with(mirror, "50"))) ==
          "lens.json: /surfaces/1/thickness: must be <= 0 here: the rays travel toward -z after an odd number of "
          "mirrors, got 50 mm");
    CHECK(where_of(lens_json(stop + ", " + with(mirror, "50"))) == "lens.json: /surfaces/1/thickness");
  }
  SECTION("two mirrors: positive again") {
    const std::string second =
        R"({"radius": -100, "thickness": %T, "material": "air", "reflect": true, "semi_diameter": 5})";
    const Lens lens = parse_lens(lens_json(stop + ", " + with(mirror, "-20") + ", " + with(second, "30")), "lens.json");
    CHECK(lens.surfaces[2].thickness == 30);
    CHECK(error_of(lens_json(stop + ", " + with(mirror, "-20") + ", " + with(second, "-30"))) ==
          "lens.json: /surfaces/2/thickness: must be >= 0 here: the rays travel toward +z after an even number of "
          "mirrors, got -30 mm");
  }
  SECTION("the stop cannot be a mirror") {
    CHECK(error_of(lens_json(R"({"stop": true, "reflect": true, "thickness": -5, "semi_diameter": 6})")) ==
          "lens.json: /surfaces/0/reflect: the stop cannot be a mirror");
  }
}

TEST_CASE("parse_lens errors name the file, the pointer and the value", "[prescription]") {
  struct Row {
    std::string text, where, what;
  };
  const std::vector<Row> rows = {
      {R"({"name": "t", "surfaces": [})", "lens.json",
       "invalid JSON: parse error at line 1, column 28: syntax error while parsing value - unexpected '}'; expected "
       "'[', '{', or a literal"},
      {"  \n", "lens.json", "invalid JSON: the file is empty"},
      {"{\"name\": nan}", "lens.json",
       "invalid JSON: parse error at line 1, column 11: syntax error while parsing value - invalid literal; last "
       "read: '\"name\": na'; nan is not a JSON number (JSON has no NaN or infinities)"},
      {"{\"name\": \"t\",\n\"surfaces\": [-1e999]}", "lens.json",
       "invalid JSON: line 2, column 14: number -1e999 is out of the range of a double (about 1.8e308)"},
      {"\"a lens\"", "lens.json: /", "must be an object, got string \"a lens\""},
      {R"({"name": "", "surfaces": []})", "lens.json: /name", "must not be empty"},
      {R"({"name": null, "surfaces": []})", "lens.json: /name", "must be a string, got null"},
      {lens_json(kStop, R"("source": 1, )"), "lens.json: /source", "must be a string, got 1"},
      {lens_json(kStop, R"("f_number": 0, )"), "lens.json: /f_number", "must be > 0, got 0"},
      {lens_json(kStop, R"("focal_length_mm": true, )"), "lens.json: /focal_length_mm",
       "must be a number, got boolean true"},
      {lens_json(kStop, R"("sensor": [36, 24], )"), "lens.json: /sensor", "must be an object, got an array"},
      {lens_json(kStop, R"("sensor": {"width_mm": 36, "height_mm": -1}, )"), "lens.json: /sensor/height_mm",
       "must be > 0, got -1 mm"},
      {lens_json(kStop, R"("sensor": {"height_mm": 24}, )"), "lens.json: /sensor", "missing required key 'width_mm'"},
      {lens_json(kStop, R"("wavelength": 550, )"), "lens.json: /",
       "unknown key 'wavelength' (did you mean 'wavelength_nm'?)"},
      {lens_json(kStop, R"("wavelength_nm": -550, )"), "lens.json: /wavelength_nm", "must be > 0, got -550 nm"},
      {lens_json(kStop, R"("wavelength_nm": 30000, )"), "lens.json: /wavelength_nm",
       "must be between 200 and 20000 nm, got 30000"},
      {singlet(kFront, R"("wavelength_nm": 3000, )"), "lens.json: /wavelength_nm",
       "3000 nm is outside the range of glass N-BK7 on surface 1 (300 to 2500 nm)"},
      {lens_json(kStop, R"("object_distance_mm": null, )"), "lens.json: /object_distance_mm",
       "must be a distance in mm or \"infinity\", got null"},
      {lens_json(kStop, R"("object_distance_mm": 0, )"), "lens.json: /object_distance_mm", "must be > 0, got 0 mm"},
      {lens_json(""), "lens.json: /surfaces", "a lens needs at least one surface"},
      {lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": 0})"), "lens.json: /surfaces/0/semi_diameter",
       "must be > 0, got 0 mm"},
      {lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": "6"})"), "lens.json: /surfaces/0/semi_diameter",
       "must be a number, got string \"6\""},
      {lens_json(R"({"stop": true, "thickness": [5], "semi_diameter": 6})"), "lens.json: /surfaces/0/thickness",
       "must be a number, got an array"},
      {singlet(R"({"radius": 12, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7})"),
       "lens.json: /surfaces/1/semi_diameter",
       "12.7 mm is larger than the surface allows (radius 12 mm, conic 0: at most 12 mm)"},
      {singlet(R"({"radius": 25.75, "conic": 4, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7})"),
       "lens.json: /surfaces/1/semi_diameter",
       "12.7 mm is larger than the surface allows (radius 25.75 mm, conic 4: at most 11.5158 mm)"},
      {singlet(R"({"radius": 25.75, "thickness": 1, "material": "N-BK7", "semi_diameter": 12.7})"),
       "lens.json: /surfaces/1/thickness",
       "surfaces 1 and 2 cross inside their rims: at x = 7.144 mm the gap is -0.01077 mm"},
      {singlet(R"({"radius": 25.75, "thickness": 3, "material": "N-BK7", "semi_diameter": 12.7, "cylindrical": "y"})"),
       "lens.json: /surfaces/1/thickness",
       "surfaces 1 and 2 cross inside their rims: at y = 12.1 mm the gap is -0.0225 mm"},
      {lens_json(R"({"radius": 25.75, "thickness": 2, "material": {"n": 1.5}, "semi_diameter": 12.7}, )" + kStop),
       "lens.json: /surfaces/1/stop", "the stop must be in air, but the medium before it is n=1.5"},
      {lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": 6, "material": "N-BK7"}, )" + kBack),
       "lens.json: /surfaces/0/stop", "the stop must be in air, but the medium after it is N-BK7"},
      {lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": 6, "conic": -1})"), "lens.json: /surfaces/0",
       "the stop is a plane: it has no conic, aspheric or cylindrical shape"},
      {singlet(R"({"thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7, "conic": -1})"),
       "lens.json: /surfaces/1/conic", "a conic needs a radius"},
      {singlet(R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7, "aspheric": 1e-6})"),
       "lens.json: /surfaces/1/aspheric", "must be an array of numbers [A4, A6, ...], got 1e-06"},
      {singlet(
           R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7, "aspheric": [0,0,0,0,0,0,0,0,0]})"),
       "lens.json: /surfaces/1/aspheric", "at most 8 coefficients (A4 to A18), got 9"},
      {singlet(
           R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7, "cylindrical": true})"),
       "lens.json: /surfaces/1/cylindrical",
       "must be \"x\" (curved along x) or \"y\" (curved along y), got boolean true"},
      {singlet(R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7, "comment": 3})"),
       "lens.json: /surfaces/1/comment", "must be a string, got 3"},
      {singlet(R"({"radius": 25.75, "thickness": 5.34, "material": {"n": 1.5, "nd": 1.5}, "semi_diameter": 12.7})"),
       "lens.json: /surfaces/1/material", "give either 'n' or 'nd' and 'vd', not both"},
      {singlet(R"({"radius": 25.75, "thickness": 5.34, "material": {"nd": 1.5}, "semi_diameter": 12.7})"),
       "lens.json: /surfaces/1/material", "missing required key 'vd'"},
      {singlet(R"({"radius": 25.75, "thickness": 5.34, "material": {"nd": 1.5, "vd": -3}, "semi_diameter": 12.7})"),
       "lens.json: /surfaces/1/material/vd", "must be an Abbe number between 0 and 200, got -3"},
      {singlet(R"({"radius": 25.75, "thickness": 5.34, "material": {"n": 7}, "semi_diameter": 12.7})"),
       "lens.json: /surfaces/1/material/n", "must be a refractive index between 1 and 5, got 7"},
      {singlet(R"({"radius": 25.75, "thickness": 5.34, "material": {"index": 1.5}, "semi_diameter": 12.7})"),
       "lens.json: /surfaces/1/material", "unknown key 'index'"},
      {singlet(R"({"radius": 25.75, "thickness": 5.34, "material": "HOYA:F2", "semi_diameter": 12.7})"),
       "lens.json: /surfaces/1/material",
       "unknown glass 'HOYA:F2' (did you mean 'SCHOTT:F2', 'CDGM:F2', 'HIKARI:F2'?)"},
      {lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": 6.25, "obscuration": -1})"),
       "lens.json: /surfaces/0/obscuration", "must be >= 0 (the radius of the central obscuration), got -1 mm"},
      {lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": 6.25, "obscuration": 6.25})"),
       "lens.json: /surfaces/0/obscuration",
       "6.25 mm must be below the semi_diameter, 6.25 mm: the obscuration would block the whole aperture"},
      {singlet(
           R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7, "obscuration": 20})"),
       "lens.json: /surfaces/1/obscuration",
       "20 mm must be below the semi_diameter, 12.7 mm: the obscuration would block the whole aperture"},
      {lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": 6.25, "obscuration": "2"})"),
       "lens.json: /surfaces/0/obscuration", "must be a number, got string \"2\""},
      {lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": 6.25, "obscuration": null})"),
       "lens.json: /surfaces/0/obscuration", "must be a number, got null"},
      {lens_json(
           R"({"stop": true, "thickness": 5, "semi_diameter": 6, "semi_diameter_mm": 6, "thicknes": 5, "Stop": true})"),
       "lens.json: /surfaces/0",
       "unknown keys 'Stop' (did you mean 'stop'?), 'semi_diameter_mm' (did you mean 'semi_diameter'?), 'thicknes' "
       "(did you mean 'thickness'?)"},
  };
  for (const Row& row : rows) {
    INFO(row.text);
    CHECK(error_of(row.text) == row.where + ": " + row.what);
    CHECK(where_of(row.text) == row.where);
  }
}

TEST_CASE("check_lens_geometry on a lens built in code", "[prescription]") {
  Lens lens = parse_lens(singlet(), "lens.json");
  CHECK_NOTHROW(check_lens_geometry(lens, "code"));
  lens.surfaces[1].obscuration = NAN;
  CHECK_THROWS_WITH(check_lens_geometry(lens, "code"),
                    "code: /surfaces/1/obscuration: must be >= 0 and below the semi_diameter (12.7 mm), got nan mm");
  lens.surfaces[1].obscuration = 12.7;
  CHECK_THROWS_WITH(check_lens_geometry(lens, "code"),
                    "code: /surfaces/1/obscuration: must be >= 0 and below the semi_diameter (12.7 mm), got 12.7 mm");
  lens.surfaces[1].obscuration = 3;
  CHECK_NOTHROW(check_lens_geometry(lens, "code"));
  lens.surfaces[2].semi_diameter = NAN;
  CHECK_THROWS_WITH(check_lens_geometry(lens, "code"), "code: /surfaces/2/semi_diameter: must be > 0, got nan mm");
  lens.surfaces.clear();
  CHECK_THROWS_WITH(check_lens_geometry(lens, "code"), "code: /surfaces: a lens needs at least one surface");
}

TEST_CASE("surface_sag", "[prescription]") {
  Surface s;
  s.radius = 50;
  CHECK(surface_sag(s, 3, 4) == Approx(25.0 / (50 + std::sqrt(2500.0 - 25))).epsilon(1e-14));
  CHECK(std::isnan(surface_sag(s, 51, 0)));
  s.profile = Profile::cylindrical_x;
  CHECK(surface_sag(s, 0, 4) == 0);
  CHECK(surface_sag(s, 4, 0) == Approx(16.0 / (50 + std::sqrt(2500.0 - 16))).epsilon(1e-14));
  s.profile = Profile::rotational;
  s.radius = 0;
  s.aspheric = {1e-3, 1e-5};
  CHECK(surface_sag(s, 2, 0) == Approx(1e-3 * 16 + 1e-5 * 64).epsilon(1e-14));
}

}  // namespace

TEST_CASE("a lens without a marked stop: the stop is the rim that limits the axial beam", "[prescription]") {
  // A plano-convex singlet alone: its two rims, 12.7 mm and 12.7 mm, meet a beam that narrows
  // after the first, so the first limits; shrink the second below the beam and it limits.
  const std::string front = R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7})";
  const Lens a =
      parse_lens(lens_json(front + R"(, {"thickness": 46.3, "material": "air", "semi_diameter": 12.7})"), "lens.json");
  CHECK(a.limiting_rim == 0);
  CHECK(aperture_stop(a) == 0);
  const Lens b =
      parse_lens(lens_json(front + R"(, {"thickness": 46.3, "material": "air", "semi_diameter": 10})"), "lens.json");
  CHECK(aperture_stop(b) == 1);
  // The entrance pupil follows: the second rim seen through the first surface.
  const ParaxialData p = paraxial(b, b.wavelength_nm);
  CHECK(p.y.entrance_pupil_semi_diameter > 10);
  CHECK(p.y.entrance_pupil_semi_diameter < 12.7);

  // Every corpus lens, its stop mark taken away: the rule finds the stop the designer marked
  // (their rims are chosen so that they do not clip the axial beam).
  for (const char* name : {"double_gauss_50mm", "cooke_triplet", "tessar", "petzval", "telephoto", "wide_angle_28mm",
                           "retrofocus_35mm", "double_gauss_f1_4", "normal_f1_2", "ultra_wide_20mm"}) {
    INFO(name);
    Lens lens = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/" + name + ".json");
    const std::size_t marked = aperture_stop(lens);
    REQUIRE(lens.surfaces[marked].stop);
    lens.surfaces[marked].stop = false;
    CHECK(find_aperture_stop(lens, lens.wavelength_nm) == marked);
  }
}

TEST_CASE("\"absorption\": false turns the glasses' absorption off; it must be a boolean", "[prescription]") {
  const std::string glass = R"({"radius": 0, "thickness": 5, "semi_diameter": 10, "material": "N-BK7"},
                               {"radius": 0, "thickness": 20, "semi_diameter": 10, "material": "air"})";
  CHECK(parse_lens(lens_json(glass), "lens.json").absorption);
  CHECK_FALSE(parse_lens(lens_json(glass, R"("absorption": false, )"), "lens.json").absorption);
  CHECK(error_of(lens_json(glass, R"("absorption": "off", )")) ==
        "lens.json: /absorption: must be true or false, got string \"off\"");
  CHECK(where_of(lens_json(glass, R"("absorption": "off", )")) == "lens.json: /absorption");
}

TEST_CASE("a surface's coating: none, one layer, a stack; bad layers are errors naming the field", "[prescription]") {
  const auto lens_with = [](const std::string& coating) {
    return lens_json(R"({"radius": 0, "thickness": 5, "semi_diameter": 10, "material": "N-BK7", "coating": )" +
                     coating + R"(}, {"radius": 0, "thickness": 20, "semi_diameter": 10, "material": "air"})");
  };
  const auto first_coating = [&](const std::string& coating) {
    return parse_lens(lens_with(coating), "lens.json").surfaces[0].coating;
  };
  CHECK(first_coating(R"("none")").empty());
  const Coating mgf2 = first_coating(R"({"material": "MgF2", "quarter_wave_nm": 550})");
  REQUIRE(mgf2.layers.size() == 1);
  CHECK(mgf2.layers[0].index == kMgF2Index);
  CHECK(mgf2.layers[0].thickness_nm == Approx(550 / (4 * kMgF2Index)));
  const Coating by_index = first_coating(R"({"index": 1.46, "quarter_wave_nm": 500})");
  CHECK(by_index.layers[0].thickness_nm == Approx(500 / (4 * 1.46)));
  // A catalogue glass's index at the quarter-wave wavelength.
  const Coating glass = first_coating(R"({"material": "N-SF6", "quarter_wave_nm": 600})");
  CHECK(glass.layers[0].index == Approx(OpticalMaterial("N-SF6").get_index(600)));
  const Coating stack =
      first_coating(R"({"layers": [{"index": 1.38, "thickness_nm": 95}, {"index": 2.05, "thickness_nm": 130}]})");
  REQUIRE(stack.layers.size() == 2);
  CHECK(stack.layers[1].index == 2.05);
  CHECK(stack.layers[1].thickness_nm == 130);
  CHECK(parse_lens(lens_json(R"({"radius": 0, "thickness": 20, "semi_diameter": 10, "material": "air"})"), "lens.json")
            .surfaces[0]
            .coating.empty());

  struct Bad {
    std::string coating, where, what;
  };
  const Bad bad[] = {
      {R"({"layers": [{"index": 1.38, "thickness_nm": -5}]})", "lens.json: /surfaces/0/coating/layers/0/thickness_nm",
       "must be >= 0 nm, got -5 nm"},
      {R"({"index": 0.9, "thickness_nm": 100})", "lens.json: /surfaces/0/coating/index",
       "must be a refractive index between 1 and 5, got 0.9"},
      {R"({"material": "Unobtainium", "quarter_wave_nm": 550})", "lens.json: /surfaces/0/coating/material",
       "unknown glass 'Unobtainium'; a coating layer is MgF2 (n = 1.38), a catalogue glass, or {\"index\": n}"},
      {R"({"index": 1.38})", "lens.json: /surfaces/0/coating",
       "give the layer's 'thickness_nm' or its 'quarter_wave_nm' (one of them)"},
      {R"({"index": 1.38, "material": "MgF2", "quarter_wave_nm": 550})", "lens.json: /surfaces/0/coating",
       "give the layer's 'index' or its 'material' (one of them)"},
      {R"({"layers": []})", "lens.json: /surfaces/0/coating/layers",
       "must be a non-empty array of layers {\"index\": n, \"thickness_nm\": t}, got an array"},
      {R"({"index": 1.38, "quarter_wave_nm": 0})", "lens.json: /surfaces/0/coating/quarter_wave_nm",
       "must be > 0, got 0 nm"},
      {R"("AR")", "lens.json: /surfaces/0/coating",
       "must be \"none\", a layer {\"material\": \"MgF2\", \"quarter_wave_nm\": 550} or {\"layers\": [...]}, got "
       "string \"AR\""},
      {R"({"index": 1.38, "thikness_nm": 5})", "lens.json: /surfaces/0/coating",
       "unknown key 'thikness_nm' (did you mean 'thickness_nm'?)"},
  };
  for (const Bad& b : bad) {
    CAPTURE(b.coating);
    CHECK(where_of(lens_with(b.coating)) == b.where);
    CHECK(error_of(lens_with(b.coating)) == b.where + ": " + b.what);
  }
  CHECK(error_of(lens_json(
            R"({"stop": true, "thickness": 5, "semi_diameter": 4, "coating": {"index": 1.38, "thickness_nm": 90}},
                              {"radius": 0, "thickness": 20, "semi_diameter": 10, "material": "N-BK7"},
                              {"radius": 0, "thickness": 20, "semi_diameter": 10, "material": "air"})")) ==
        "lens.json: /surfaces/0/coating: the stop is not a glass surface: it takes no coating");
}
