// RayCsvReader from strings: the wavelength of each row, from its lambda_nm column or the
// default, and the errors (the whole text, "file:line: what").
#include "compile/ray_csv.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>
#include <string>

#include "base/error.h"

namespace {

using namespace polyopt;

/// The message the reader throws on the first bad row of `text`, or "" when every row reads.
std::string error_of(const std::string& text, double default_lambda_nm) {
  std::istringstream in(text);
  try {
    RayCsvReader reader(in, "rays.csv", default_lambda_nm);
    RayIn ray;
    while (reader.next(ray)) {
    }
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST_CASE("ray_csv: a row's wavelength is its lambda_nm column, else the default", "[ray_csv]") {
  std::istringstream plain("x,y,dx,dy\n1,2,0.1,-0.2\n");
  RayCsvReader four(plain, "rays.csv", 587.56);
  RayIn ray;
  REQUIRE(four.next(ray));
  CHECK_FALSE(four.has_wavelength());
  CHECK(ray.lambda_nm == 587.56);
  CHECK(ray.dy == -0.2);
  CHECK_FALSE(four.next(ray));

  // With the column, the default is never used, so it need not be a wavelength.
  std::istringstream spectral("x,y,dx,dy,lambda_nm\n1,2,0.1,-0.2,486.1\n");
  RayCsvReader five(spectral, "rays.csv", 0.0);
  REQUIRE(five.next(ray));
  CHECK(five.has_wavelength());
  CHECK(ray.lambda_nm == 486.1);
}

TEST_CASE("ray_csv: without a lambda_nm column a default wavelength that is not > 0 is an error on the row",
          "[ray_csv]") {
  // The row has four fields; the message must not read a fifth.
  CHECK(error_of("x,y,dx,dy\n0,0,0,0\n", 0.0) ==
        "rays.csv:2: no lambda_nm column, and the default wavelength 0 nm is not > 0: add a lambda_nm column");
  CHECK(error_of("x,y,dx,dy\n\n0,0,0,0\n", -550.0) ==
        "rays.csv:3: no lambda_nm column, and the default wavelength -550 nm is not > 0: add a lambda_nm column");
  CHECK(error_of("x,y,dx,dy\n0,0,0,0\n", NAN) ==
        "rays.csv:2: no lambda_nm column, and the default wavelength nan nm is not > 0: add a lambda_nm column");
  // A file with no rows needs no wavelength.
  CHECK(error_of("x,y,dx,dy\n", 0.0).empty());
  // The column's own value is reported as written.
  CHECK(error_of("x,y,dx,dy,lambda_nm\n0,0,0,0,-1e2\n", 550.0) == "rays.csv:2: lambda_nm: must be > 0, got -1e2");
}

}  // namespace

TEST_CASE("ray_csv: numbers as C writes them, under any locale; overflow is an error, underflow is zero", "[ray_csv]") {
  std::istringstream text("x,y,dx,dy\n+1.5,-2e-3,1e-400,0.25\n");
  RayCsvReader reader(text, "rays.csv", 550.0);
  RayIn ray;
  REQUIRE(reader.next(ray));
  CHECK(ray.x == 1.5);
  CHECK(ray.y == -2e-3);
  CHECK(ray.dx == 0.0);
  CHECK(ray.dy == 0.25);
  CHECK(error_of("x,y,dx,dy\n1e400,0,0,0\n", 550.0) ==
        "rays.csv:2: x: 1e400 is out of the range of a double (about 1.8e308)");
  CHECK(error_of("x,y,dx,dy\n0,-1e999,0,0\n", 550.0) ==
        "rays.csv:2: y: -1e999 is out of the range of a double (about 1.8e308)");
  // A decimal comma, a hexadecimal number, spaces and trailing text are not numbers of a ray file.
  CHECK(error_of("x,y,dx,dy\n0,0,0,0\n\"1,5\",0,0,0\n", 550.0).find("rays.csv:3:") == 0);
  CHECK(error_of("x,y,dx,dy\n0x10,0,0,0\n", 550.0) == "rays.csv:2: x: not a number: '0x10'");
  CHECK(error_of("x,y,dx,dy\n1.5mm,0,0,0\n", 550.0) == "rays.csv:2: x: not a number: '1.5mm'");
  CHECK(error_of("x,y,dx,dy\n0,0,nan,0\n", 550.0) == "rays.csv:2: dx: must be finite, got nan");
}
