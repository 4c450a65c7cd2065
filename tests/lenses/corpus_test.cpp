// The corpus of real lenses: every prescription loads, its paraxial focal length matches its
// source's value, and its geometry is consistent.
#include <catch2/catch.hpp>

#include <dirent.h>

#include <algorithm>
#include <string>
#include <vector>

#include "compile/prescription.h"
#include "optics/paraxial.h"

using namespace polyopt;

std::vector<std::string> corpus_files() {
  std::vector<std::string> files;
  const std::string dir = std::string(POLYOPT_SOURCE_DIR) + "/lenses";
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* e = readdir(d)) {
      const std::string name = e->d_name;
      if (name.size() > 5 && name.substr(name.size() - 5) == ".json" && name != "regression.json")
        files.push_back(dir + "/" + name);
    }
    closedir(d);
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST_CASE("the corpus has the lens kinds a user expects", "[corpus]") {
  const auto files = corpus_files();
  CHECK(files.size() >= 12);
  bool cylindrical = false, aspheric = false;
  for (const auto& f : files) {
    const Lens lens = load_lens(f);
    for (const auto& s : lens.surfaces) {
      cylindrical = cylindrical || s.profile != Profile::rotational;
      aspheric = aspheric || s.is_aspheric();
    }
  }
  CHECK(cylindrical);
  CHECK(aspheric);
}

TEST_CASE("each corpus lens's paraxial focal length matches its source within 0.5 %", "[corpus]") {
  for (const auto& f : corpus_files()) {
    const Lens lens = load_lens(f);
    INFO(f);
    REQUIRE(!lens.source.empty());
    REQUIRE(lens.focal_length_mm != 0);
    const ParaxialData p = paraxial(lens, lens.wavelength_nm);
    CAPTURE(p.y.efl, lens.focal_length_mm);
    CHECK(std::abs(p.y.efl - lens.focal_length_mm) <= 0.005 * std::abs(lens.focal_length_mm));
    const double fx = lens.focal_length_x_mm != 0 ? lens.focal_length_x_mm : lens.focal_length_mm;
    CAPTURE(p.x.efl, fx);
    CHECK(std::abs(p.x.efl - fx) <= 0.005 * std::abs(fx));
    // The image plane of the prescription is at its paraxial focus.
    CAPTURE(p.y.image_distance, lens.surfaces.back().thickness);
    CHECK(std::abs(p.y.image_distance - lens.surfaces.back().thickness) <=
          0.002 * std::abs(lens.focal_length_mm) + 0.01);
  }
}

TEST_CASE("each corpus lens has consistent rims", "[corpus]") {
  for (const auto& f : corpus_files()) {
    INFO(f);
    const Lens lens = load_lens(f);
    CHECK_NOTHROW(check_lens_geometry(lens, f));
    int stops = 0;
    for (const auto& s : lens.surfaces) {
      stops += s.stop;
      if (s.radius != 0 && s.profile == Profile::rotational && s.conic == 0)
        CHECK(s.semi_diameter <= std::abs(s.radius));
    }
    CHECK(stops == 1);
  }
}
