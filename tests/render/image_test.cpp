// PFM round trips, PSNR of a known difference, bad PFM files.
#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>

#include "base/error.h"
#include "render/image.h"

using namespace polyopt;

TEST_CASE("image: PFM round trip, and the RMS and PSNR of a known difference", "[render]") {
  Image a;
  a.width = 3, a.height = 2;
  a.rgb = {0, 0.5f, 1, 0.25f, 0.125f, 2, 1, 1, 1, 0, 0, 0, 0.75f, 0.5f, 0.25f, 4, 3, 2};
  const std::string path = "image_test_roundtrip.pfm";
  write_pfm(a, path);
  const Image b = read_pfm(path);
  std::remove(path.c_str());
  CHECK(b.width == 3);
  CHECK(b.height == 2);
  CHECK(b.rgb == a.rgb);
  CHECK(compare_images(a, b).rms == 0);
  Image c = a;
  for (float& v : c.rgb) v += 0.1f;  // every channel off by 0.1: rms 0.1, peak 4
  const ImageDifference d = compare_images(a, c);
  CHECK(std::abs(d.rms - 0.1) < 1e-6);
  CHECK(d.peak == 4);
  CHECK(std::abs(d.psnr_db - 20 * std::log10(40.0)) < 1e-4);
}

TEST_CASE("image: bad PFM files are clear errors", "[render]") {
  std::istringstream truncated("PF\n4 4\n-1.0\n" + std::string(10, '\0'));
  CHECK_THROWS_WITH(read_pfm(truncated, "t.pfm"), Catch::Contains("t.pfm") && Catch::Contains("truncated"));
  std::istringstream grey("Pf\n1 1\n-1.0\n");
  CHECK_THROWS_WITH(read_pfm(grey, "g.pfm"), Catch::Contains("not a colour PFM"));
  std::istringstream big_endian("PF\n1 1\n1.0\n" + std::string(12, '\0'));
  CHECK_THROWS_WITH(read_pfm(big_endian, "b.pfm"), Catch::Contains("big-endian"));
  std::istringstream huge("PF\n100000 1\n-1.0\n");
  CHECK_THROWS_WITH(read_pfm(huge, "h.pfm"), Catch::Contains("bad PFM header"));
}
