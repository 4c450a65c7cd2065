// End-to-end tests of the polyopt binary (POLYOPT_BINARY): the catalogue of bad inputs with their
// whole error texts and exit statuses, agreement of eval with the library, deterministic and
// round-tripping compile outputs, the focus / glass / validate subcommands, and an interrupted
// eval that must leave nothing behind. Each test runs in a fresh directory under /tmp.
#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "compile/compiler.h"
#include "compile/eval_plan.h"
#include "compile/evaluator.h"
#include "compile/prescription.h"
#include "emit/blob.h"
#include "emit/spelling.h"
#include "optics/material.h"
#include "optics/paraxial.h"
#include "optics/tracer.h"

#ifndef POLYOPT_BINARY
#error "the CLI tests need POLYOPT_BINARY, the path of the polyopt executable"
#endif

namespace {

namespace fs = std::filesystem;
using namespace polyopt;

std::string source_path(const std::string& relative) { return std::string(POLYOPT_SOURCE_DIR) + "/" + relative; }

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(out.good());
}

/// A fresh directory under /tmp, removed with everything in it at the end of the test.
class TempDir {
 public:
  TempDir() {
    char name[] = "/tmp/polyopt_cli_XXXXXX";
    REQUIRE(::mkdtemp(name) != nullptr);
    path_ = name;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }
  void write(const std::string& name, const std::string& bytes) const { write_bytes(*this / name, bytes); }
  void mkdir(const std::string& name) const { fs::create_directories(*this / name); }
  /// The names in a subdirectory, sorted.
  std::vector<std::string> list(const std::string& name) const {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(*this / name)) names.push_back(entry.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }

 private:
  std::string path_;
};

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct Run {
  int status = -1;  ///< exit status, or 128 + signal
  std::string out, err;
};

/// Runs `polyopt ARGS` (ARGS as shell words) in `dir`, capturing stdout, stderr and the status.
/// The captures go to dir/.capture, so they never show in a directory a test lists.
Run polyopt(const TempDir& dir, const std::string& args) {
  dir.mkdir(".capture");
  const std::string out = dir / ".capture/stdout", err = dir / ".capture/stderr";
  const std::string command = "cd " + shell_quote(dir.path()) + " && " + shell_quote(POLYOPT_BINARY) + " " + args +
                              " >" + shell_quote(out) + " 2>" + shell_quote(err) + " </dev/null";
  const int rc = std::system(command.c_str());
  Run r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
  r.out = read_bytes(out);
  r.err = read_bytes(err);
  return r;
}

// --- Inputs ---------------------------------------------------------------------------------

// The parts of a valid lens (a plano-convex N-BK7 singlet behind a stop), to be spoiled one at a time.
const std::string kStop = R"({"stop": true, "thickness": 5, "semi_diameter": 6.25})";
const std::string kFront = R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7})";
const std::string kBack = R"({"radius": 0, "thickness": 46.3, "material": "air", "semi_diameter": 12.7})";

std::string lens_json(const std::string& surfaces, const std::string& extra = "") {
  return R"({"name": "test singlet", )" + extra + R"("surfaces": [)" + surfaces + "]}\n";
}
std::string singlet(const std::string& front = kFront, const std::string& extra = "") {
  return lens_json(kStop + ", " + front + ", " + kBack, extra);
}

const std::string kRays = "x,y,dx,dy\n0,0,0,0\n1,0.5,0.01,-0.02\n";

/// A valid blob of the singlet, compiled once by the binary.
const std::string& singlet_blob() {
  static const std::string blob = [] {
    TempDir dir;
    dir.write("lens.json", singlet());
    const Run r = polyopt(dir, "compile lens.json -o .");
    REQUIRE(r.status == 0);
    return read_bytes(dir / "lens.poly");
  }();
  return blob;
}

std::string patched(std::string bytes, std::size_t at, unsigned char value) {
  bytes.at(at) = static_cast<char>(value);
  return bytes;
}

// --- a. The catalogue of bad inputs ---------------------------------------------------------

struct BadInput {
  const char* label;
  std::map<std::string, std::string> files;  ///< written into the test directory
  std::string args;                          ///< polyopt's arguments; outputs go to out/
  int status;                                ///< 1 bad input, 2 usage error
  std::string err;                           ///< the whole of stderr
};

std::string error_line(const std::string& text) { return "polyopt: error: " + text + "\n"; }
std::string usage_error(const std::string& text) {
  return "polyopt: error: " + text + "\nRun 'polyopt --help' for more information.\n";
}

std::vector<BadInput> bad_inputs() {
  const std::string compile = "compile lens.json -o out";
  const std::string eval = "eval lens.json rays.csv -o out/OUT.csv";
  const std::string eval_blob = "eval lens.poly rays.csv -o out/OUT.csv";
  const std::string& blob = singlet_blob();
  std::vector<BadInput> rows = {
      // JSON itself.
      {"invalid JSON",
       {{"lens.json", R"({"name": "t", "surfaces": [})"}},
       compile,
       1,
       error_line("lens.json: invalid JSON: parse error at line 1, column 28: syntax error while parsing value - "
                  "unexpected '}'; expected '[', '{', or a literal")},
      {"empty file", {{"lens.json", "\n"}}, compile, 1, error_line("lens.json: invalid JSON: the file is empty")},
      {"trailing garbage",
       {{"lens.json", R"({"name": "t", "surfaces": []} x)"}},
       compile,
       1,
       error_line("lens.json: invalid JSON: parse error at line 1, column 31: syntax error while parsing value - "
                  "invalid literal; last read: '\"surfaces\": []} x'; expected end of input")},
      {"NaN",
       {{"lens.json", lens_json(R"({"stop": true, "thickness": NaN, "semi_diameter": 6.25})")}},
       compile,
       1,
       error_line("lens.json: invalid JSON: parse error at line 1, column 67: syntax error while parsing value - "
                  "invalid literal; last read: '\"thickness\": N'; NaN is not a JSON number (JSON has no NaN or "
                  "infinities)")},
      {"Infinity",
       {{"lens.json", singlet(R"({"radius": Infinity, "thickness": 5, "material": "N-BK7", "semi_diameter": 12.7})")}},
       compile,
       1,
       error_line("lens.json: invalid JSON: parse error at line 1, column 105: syntax error while parsing value - "
                  "invalid literal; last read: '\"radius\": I'; Infinity is not a JSON number (JSON has no NaN or "
                  "infinities)")},
      {"-Infinity",
       {{"lens.json", "{\"name\": \"t\",\n \"wavelength_nm\": -Infinity}"}},
       compile,
       1,
       error_line("lens.json: invalid JSON: parse error at line 2, column 20: syntax error while parsing value - "
                  "invalid number; expected digit after '-'; last read: '-I'; -Infinity is not a JSON number (JSON "
                  "has no NaN or infinities)")},
      {"number overflow",
       {{"lens.json", "{\"name\": \"t\",\n  \"wavelength_nm\": 1e400, \"surfaces\": []}"}},
       compile,
       1,
       error_line("lens.json: invalid JSON: line 2, column 20: number 1e400 is out of the range of a double "
                  "(about 1.8e308)")},
      // Types.
      {"top level not an object",
       {{"lens.json", "[1, 2]"}},
       compile,
       1,
       error_line("lens.json: /: must be an object, got an array")},
      {"name not a string",
       {{"lens.json", R"({"name": 5, "surfaces": []})"}},
       compile,
       1,
       error_line("lens.json: /name: must be a string, got 5")},
      {"number as a string",
       {{"lens.json", lens_json(R"({"stop": true, "thickness": "5", "semi_diameter": 6.25})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/0/thickness: must be a number, got string \"5\"")},
      {"surfaces not an array",
       {{"lens.json", R"({"name": "t", "surfaces": {}})"}},
       compile,
       1,
       error_line("lens.json: /surfaces: must be an array of surfaces, got an object")},
      {"surface not an object",
       {{"lens.json", lens_json("5")}},
       compile,
       1,
       error_line("lens.json: /surfaces/0: must be an object, got 5")},
      {"stop not a boolean",
       {{"lens.json", lens_json(R"({"stop": "yes", "thickness": 5, "semi_diameter": 6.25})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/0/stop: must be true or false, got string \"yes\"")},
      {"material a number",
       {{"lens.json", singlet(R"({"radius": 25.75, "thickness": 5.34, "material": 1.5, "semi_diameter": 12.7})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/material: must be a glass name or an object, got 1.5")},
      {"aspheric coefficient a string",
       {{"lens.json",
         singlet(
             R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7, "aspheric": [0, "a"]})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/aspheric/1: must be a number, got string \"a\"")},
      {"cylindrical axis z",
       {{"lens.json",
         singlet(
             R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7, "cylindrical": "z"})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/cylindrical: must be \"x\" (curved along x) or \"y\" (curved along y), got "
                  "string \"z\"")},
      {"object distance a word",
       {{"lens.json", singlet(kFront, R"("object_distance_mm": "far", )")}},
       compile,
       1,
       error_line("lens.json: /object_distance_mm: must be a distance in mm or \"infinity\", got string \"far\"")},
      // Missing fields.
      {"missing name",
       {{"lens.json", R"({"surfaces": []})"}},
       compile,
       1,
       error_line("lens.json: /: missing required key 'name'")},
      {"missing surfaces",
       {{"lens.json", R"({"name": "t"})"}},
       compile,
       1,
       error_line("lens.json: /: missing required key 'surfaces'")},
      {"missing thickness",
       {{"lens.json", lens_json(R"({"stop": true, "semi_diameter": 6.25})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/0: missing required key 'thickness'")},
      {"missing material",
       {{"lens.json", singlet(R"({"radius": 25.75, "thickness": 5.34, "semi_diameter": 12.7})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1: missing required key 'material'")},
      {"missing semi-diameter",
       {{"lens.json", lens_json(R"({"stop": true, "thickness": 5})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/0: missing required key 'semi_diameter'")},
      {"empty surface list",
       {{"lens.json", lens_json("")}},
       compile,
       1,
       error_line("lens.json: /surfaces: a lens needs at least one surface")},
      // Values.
      {"zero semi-diameter",
       {{"lens.json", singlet(R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 0})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/semi_diameter: must be > 0, got 0 mm")},
      {"negative semi-diameter",
       {{"lens.json", lens_json(R"({"stop": true, "thickness": 5, "semi_diameter": -3})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/0/semi_diameter: must be > 0, got -3 mm")},
      {"semi-diameter beyond the radius",
       {{"lens.json", singlet(R"({"radius": 10, "thickness": 5.34, "material": "N-BK7", "semi_diameter": 12.7})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/semi_diameter: 12.7 mm is larger than the surface allows (radius 10 mm, "
                  "conic 0: at most 10 mm)")},
      {"surfaces crossing inside their rims",
       {{"lens.json", singlet(R"({"radius": 25.75, "thickness": 1, "material": "N-BK7", "semi_diameter": 12.7})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/thickness: surfaces 1 and 2 cross inside their rims: at x = 7.144 mm the "
                  "gap is -0.01077 mm")},
      {"negative thickness without a mirror",
       {{"lens.json",
         lens_json(R"({"stop": true, "thickness": -5, "semi_diameter": 6.25}, )" + kFront + ", " + kBack)}},
       compile,
       1,
       error_line("lens.json: /surfaces/0/thickness: must be >= 0 here: the rays travel toward +z after an even "
                  "number of mirrors, got -5 mm")},
      {"positive thickness after a mirror",
       {{"lens.json",
         lens_json(kStop +
                   R"(, {"radius": -200, "thickness": 50, "material": "air", "reflect": true, "semi_diameter": 12})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/thickness: must be <= 0 here: the rays travel toward -z after an odd "
                  "number of mirrors, got 50 mm")},
      {"stop inside glass",
       {{"lens.json", lens_json(R"({"radius": 25.75, "thickness": 2, "material": "N-BK7", "semi_diameter": 12.7}, )"
                                R"({"stop": true, "thickness": 3.34, "semi_diameter": 6.25}, )" +
                                kBack)}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/stop: the stop must be in air, but the medium before it is N-BK7")},
      {"two stops",
       {{"lens.json", lens_json(kStop + ", " + kStop)}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/stop: a lens has one aperture stop, and surface 0 is the stop already")},
      {"curved stop",
       {{"lens.json", lens_json(R"({"stop": true, "radius": 5, "thickness": 5, "semi_diameter": 6.25})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/0/radius: the stop is a plane: radius must be absent or 0, got 5")},
      {"index below 1",
       {{"lens.json",
         singlet(R"({"radius": 25.75, "thickness": 5.34, "material": {"nd": 0.5, "vd": 60}, "semi_diameter": 12.7})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/material/nd: must be a refractive index between 1 and 5, got 0.5")},
      {"wavelength out of range",
       {{"lens.json", singlet(kFront, R"("wavelength_nm": 100, )")}},
       compile,
       1,
       error_line("lens.json: /wavelength_nm: must be between 200 and 20000 nm, got 100")},
      {"negative object distance",
       {{"lens.json", singlet(kFront, R"("object_distance_mm": -5, )")}},
       compile,
       1,
       error_line("lens.json: /object_distance_mm: must be > 0, got -5 mm")},
      {"unknown glass",
       {{"lens.json", singlet(R"({"radius": 25.75, "thickness": 5.34, "material": "N-BK8", "semi_diameter": 12.7})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/1/material: unknown glass 'N-BK8' (did you mean 'N-BK7', 'N-BK10', "
                  "'N-BAK1'?)")},
      {"unknown top-level keys",
       {{"lens.json", R"({"name": "t", "surfce": [], "focal_lenght_mm": 3, "zzz": 1})"}},
       compile,
       1,
       error_line("lens.json: /: unknown keys 'focal_lenght_mm' (did you mean 'focal_length_mm', "
                  "'focal_length_x_mm'?), 'surfce' (did you mean 'source', 'surfaces'?), 'zzz'")},
      {"unknown surface keys",
       {{"lens.json",
         lens_json(
             R"({"stop": true, "thickness": 5, "semi_diameter": 6.25, "radiuss": 3, "materail": "air", "foo": 1})")}},
       compile,
       1,
       error_line("lens.json: /surfaces/0: unknown keys 'foo', 'materail' (did you mean 'material'?), 'radiuss' (did "
                  "you mean 'radius'?)")},
      {"unknown sensor key without its unit",
       {{"lens.json", singlet(kFront, R"("sensor": {"width_mm": 4, "height": 3}, )")}},
       compile,
       1,
       error_line("lens.json: /sensor: unknown key 'height' (did you mean 'height_mm'?)")},
      {"missing lens file", {}, compile, 1, error_line("lens.json: cannot open: No such file or directory")},
      // Degrees.
      {"degree 0",
       {{"lens.json", singlet()}},
       compile + " --degree 0",
       1,
       error_line("--degree: must be between 1 and 15, got 0")},
      {"degree 16",
       {{"lens.json", singlet()}},
       compile + " --degree 16",
       1,
       error_line("--degree: must be between 1 and 15, got 16")},
      {"degree 1000000",
       {{"lens.json", singlet()}},
       compile + " --degree 1000000",
       1,
       error_line("--degree: must be between 1 and 15, got 1000000")},
      {"degree beyond int",
       {{"lens.json", singlet()}},
       compile + " --degree 99999999999",
       2,
       usage_error("Could not convert: --degree = 99999999999")},
      {"degree not a number",
       {{"lens.json", singlet()}},
       compile + " --degree five",
       2,
       usage_error("Could not convert: --degree = five")},
      // Ranges of the options that only the command line has (CLI11 validators).
      {"validate with no rays",
       {{"lens.json", singlet()}},
       "validate lens.json --rays 0",
       2,
       usage_error("--rays: Value 0 not in range 1 to 10000000")},
      {"bench repeated zero times",
       {{"lens.json", singlet()}},
       "bench lens.json --repeat 0",
       2,
       usage_error("--repeat: Value 0 not in range 1 to 1000")},
      {"bench compile table below degree 3",
       {{"lens.json", singlet()}},
       "bench lens.json --max-degree 2",
       2,
       usage_error("--max-degree: Value 2 not in range 3 to 15")},
      {"eval degree 16",
       {{"lens.json", singlet()}, {"rays.csv", kRays}},
       eval + " --degree 16",
       1,
       error_line("--degree: must be between 1 and 15, got 16")},
      // Ray files.
      {"ray wavelength outside the glasses' range",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dx,dy,lambda_nm\n0,0,0,0,550\n0,0,0,0,120\n"}},
       eval + " --exact",
       1,
       error_line(
           "rays.csv:3: lambda_nm 120 is outside the range where the lens's glasses are defined (300 to 2500 nm)")},
      {"ray CSV with a wrong header",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dz,dy\n0,0,0,0\n"}},
       eval,
       1,
       error_line("rays.csv:1: bad header 'x,y,dz,dy': expected x,y,dx,dy or x,y,dx,dy,lambda_nm")},
      {"empty ray CSV",
       {{"lens.json", singlet()}, {"rays.csv", ""}},
       eval,
       1,
       error_line("rays.csv:1: empty file: expected the header x,y,dx,dy[,lambda_nm]")},
      {"ray CSV with a non-number",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dx,dy\n0,0,0,0\n0,abc,0,0\n"}},
       eval,
       1,
       error_line("rays.csv:3: y: not a number: 'abc'")},
      {"ray CSV with nan",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dx,dy\n0,0,nan,0\n"}},
       eval,
       1,
       error_line("rays.csv:2: dx: must be finite, got nan")},
      {"ray CSV with an overflowing number",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dx,dy\n1e400,0,0,0\n"}},
       eval,
       1,
       error_line("rays.csv:2: x: 1e400 is out of the range of a double (about 1.8e308)")},
      {"direction cosines with dx^2 + dy^2 = 1",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dx,dy\n0,0,0.8,0.6\n"}},
       eval,
       1,
       error_line("rays.csv:2: direction cosines dx = 0.8, dy = 0.6 have dx^2 + dy^2 = 1, which must be < 1")},
      {"direction cosines with dx^2 + dy^2 > 1",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dx,dy\n0,0,0,0\n0,0,1.5,0\n"}},
       eval,
       1,
       error_line("rays.csv:3: direction cosines dx = 1.5, dy = 0 have dx^2 + dy^2 = 2.25, which must be < 1")},
      {"ragged row, short",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dx,dy\n0,0,0,0\n\n0,0,0\n"}},
       eval,
       1,
       error_line("rays.csv:4: expected 4 fields (x,y,dx,dy), got 3")},
      {"ragged row, long",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dx,dy,lambda_nm\n0,0,0,0,550,1\n"}},
       eval,
       1,
       error_line("rays.csv:2: expected 5 fields (x,y,dx,dy,lambda_nm), got 6")},
      {"negative wavelength",
       {{"lens.json", singlet()}, {"rays.csv", "x,y,dx,dy,lambda_nm\n0,0,0,0,-5\n"}},
       eval,
       1,
       error_line("rays.csv:2: lambda_nm: must be > 0, got -5")},
      {"missing ray file",
       {{"lens.json", singlet()}},
       eval,
       1,
       error_line("rays.csv: cannot open: No such file or directory")},
      // Blobs.
      {"truncated blob",
       {{"lens.poly", blob.substr(0, 100)}, {"rays.csv", kRays}},
       eval_blob,
       1,
       error_line(fmt::format("lens.poly: truncated: expected {} bytes, got 100", blob.size()))},
      {"blob shorter than its frame",
       {{"lens.poly", blob.substr(0, 5)}, {"rays.csv", kRays}},
       eval_blob,
       1,
       error_line("lens.poly: truncated: expected at least 24 bytes, got 5")},
      {"blob with a flipped byte",
       {{"lens.poly", patched(blob, 200, static_cast<unsigned char>(blob[200] ^ 0x40))}, {"rays.csv", kRays}},
       eval_blob,
       1,
       error_line("lens.poly: checksum mismatch (the file is damaged)")},
      {"blob of another version",
       {{"lens.poly", patched(blob, 8, 7)}, {"rays.csv", kRays}},
       eval_blob,
       1,
       error_line("lens.poly: blob format version 7 is not supported (this polyopt reads versions 3 to 6)")},
      {"not a blob",
       {{"lens.poly", "hello, world\n"}, {"rays.csv", kRays}},
       eval_blob,
       1,
       error_line("lens.poly: not a polyopt blob (bad magic)")},
      {"empty blob",
       {{"lens.poly", ""}, {"rays.csv", kRays}},
       eval_blob,
       1,
       error_line("lens.poly: truncated: expected at least 24 bytes, got 0")},
      {"exact with a blob",
       {{"lens.poly", blob}, {"rays.csv", kRays}},
       eval_blob + " --exact",
       1,
       error_line("lens.poly: --exact needs the prescription (LENS.json), not a compiled blob")},
      // Import: the file and line, and nothing written.
      {"import: a tilt",
       {{"lens.seq", "SO 0 1e10\nS 0 5\nSTO\nCIR 5\nADE 3\nS 0.02 4 NBK7_SCHOTT\nS 0 40\nSI 0 0\n"}},
       "import lens.seq -o out/lens.json",
       1,
       error_line("lens.seq:5: ADE is a tilt about x, which polyopt cannot import")},
      {"import: a coordinate break",
       {{"lens.zmx", "MODE SEQ\nSURF 0\n  DISZ INFINITY\nSURF 1\n  TYPE COORDBRK\n"}},
       "import lens.zmx -o out/lens.json",
       1,
       error_line("lens.zmx:5: TYPE COORDBRK is a coordinate break (tilt or decentre), which polyopt cannot import")},
      {"import: a short pbrt row",
       {{"lens.dat", "0 5 0 12\n50 5 1.5\n"}},
       "import lens.dat -o out/lens.json",
       1,
       error_line("lens.dat:2: a lens row has 4 columns (radius, thickness, index, aperture diameter), got 3")},
      {"compile: a bad pbrt row",
       {{"lens.dat", "0 5 0 12\n50 5 1.5\n"}},
       "compile lens.dat -o out",
       1,
       error_line("lens.dat:2: a lens row has 4 columns (radius, thickness, index, aperture diameter), got 3")},
      {"import: no pupil for the rims",
       {{"lens.seq", "SO 0 1e10\nS 0.02 4 NBK7_SCHOTT\nS 0 40\nSI 0 0\n"}},
       "import lens.seq -o out/lens.json",
       1,
       error_line("lens.seq: line 2 (S 1): the surface has no semi-diameter, and the file gives no entrance pupil "
                  "diameter or f-number to derive one from")},
      {"import: unknown format",
       {{"lens.seq", "SO 0 1e10\n"}},
       "import lens.seq --format codev -o out/lens.json",
       1,
       error_line("--format: unknown format 'codev': one of json, zmx, seq, pbrt")},
      {"import of a prescription",
       {{"lens.json", singlet()}},
       "import lens.json -o out/lens2.json",
       1,
       error_line("lens.json: is a JSON prescription already (import reads .zmx, .seq, .dat)")},
      {"eval: both inputs on stdin",
       {},
       "eval - - -o out/r.csv",
       1,
       error_line("eval: LENS and RAYS.csv cannot both be standard input (-)")},
      // Usage.
      // Poor (reported): an unknown subcommand is reported as a missing one, without its name.
      {"unknown subcommand", {}, "frobnicate", 2, usage_error("unknown subcommand 'frobnicate'")},
      {"misspelled subcommand",
       {},
       "compiel lens.json",
       2,
       usage_error("unknown subcommand 'compiel' (did you mean 'compile'?)")},
      {"no subcommand", {}, "", 2, usage_error("A subcommand is required")},
      {"unknown flag",
       {{"lens.json", singlet()}},
       compile + " --bogus",
       2,
       usage_error("The following argument was not expected: --bogus")},
      {"missing positional", {}, "compile -o out", 2, usage_error("LENS.json is required")},
      {"eval without rays",
       {{"lens.json", singlet()}},
       "eval lens.json -o out/OUT.csv",
       2,
       usage_error("RAYS.csv is required")},
  };
  // sample and render.
  const std::string sample = "sample lens.json pts.csv -o out/OUT.csv";
  std::vector<BadInput> more = {
      {"sample: header",
       {{"lens.json", singlet()}, {"pts.csv", "x,y,dx,dy\n0,0,0,0\n"}},
       sample,
       1,
       error_line("pts.csv:1: header 'x,y,dx,dy': expected x,y,u,v or x,y,u,v,lambda_nm")},
      {"sample: stop point outside the disc",
       {{"lens.json", singlet()}, {"pts.csv", "x,y,u,v\n0,0,0,0\n0,0,0.9,0.9\n"}},
       sample,
       1,
       error_line("pts.csv:3: stop point u = 0.9, v = 0.9 is outside the unit disc (u^2 + v^2 must be <= 1)")},
      {"sample: not a number",
       {{"lens.json", singlet()}, {"pts.csv", "x,y,u,v\n0,abc,0,0\n"}},
       sample,
       1,
       error_line("pts.csv:2: y 'abc' is not a finite number")},
      {"sample: --fstop faster than the lens",
       {{"lens.json", singlet()}, {"pts.csv", "x,y,u,v\n0,0,0,0\n"}},
       sample + " --fstop 1",
       1,
       error_line("--fstop: f-number 1 is faster than the lens's own f/3.97: stopping down only makes it larger")},
      {"render: unknown scene",
       {{"lens.json", singlet()}},
       "render lens.json --scene bokey -o out/a.png",
       1,
       error_line("--scene: unknown scene 'bokey': expected chart, bokeh or flare (did you mean 'bokeh'?)")},
      {"render: no output",
       {{"lens.json", singlet()}},
       "render lens.json",
       1,
       error_line("-o: give the output: -o IMAGE.png and/or --raw IMAGE.pfm")},
      {"render: width",
       {{"lens.json", singlet()}},
       "render lens.json --width 0 -o out/a.png",
       1,
       error_line("--width: 0 is not in 1..16384")},
      {"render: scene file with an unknown key",
       {{"lens.json", singlet()}, {"s.json", R"({"lights": [{"distance_mm": 100, "radius": 2, "radiance": 1}]})"}},
       "render lens.json --scene s.json -o out/a.png",
       1,
       error_line("s.json: /lights/0: unknown key 'radius' (did you mean 'radius_mm'?)")},
      {"render: scene file with a missing texture",
       {{"lens.json", singlet()},
        {"s.json", R"({"planes": [{"distance_mm": 100, "size_mm": [10, 10], "texture": "gone.png"}]})"}},
       "render lens.json --scene s.json -o out/a.png",
       1,
       error_line("s.json: /planes/0/texture: cannot open 'gone.png': No such file or directory")},
      {"render: --exact on a device",
       {{"lens.json", singlet()}},
       "render lens.json --exact --device pthread -o out/a.png",
       1,
       error_line("--device: --exact runs on the CPU")},
      {"sample --from-object: not a distance",
       {{"lens.json", singlet()}, {"pts.csv", "x,y,u,v\n0,0,0,0\n"}},
       sample + " --from-object far",
       1,
       error_line("--from-object: 'far' is not a distance in mm > 0 or 'infinity'")},
      {"sample --from-object infinity: not a direction",
       {{"lens.json", singlet()}, {"pts.csv", "x,y,u,v\n0,0,0,0\n0.8,0.8,0,0\n"}},
       sample + " --from-object infinity",
       1,
       error_line("pts.csv:3: direction dx = 0.8, dy = 0.8 is not a direction (dx^2 + dy^2 must be < 1)")},
      {"render --compare: not a PFM",
       {{"a.pfm", "P6\n1 1\n255\nabc"}},
       "render --compare a.pfm a.pfm",
       1,
       error_line("a.pfm: not a colour PFM: it starts with 'P6', expected 'PF'")},
      {"render --compare: sizes differ",
       {{"a.pfm", std::string("PF\n1 1\n-1.0\n") + std::string(12, '\0')},
        {"b.pfm", std::string("PF\n2 1\n-1.0\n") + std::string(24, '\0')}},
       "render --compare a.pfm b.pfm",
       1,
       error_line("--compare: the images differ in size: 1 x 1 and 2 x 1")},
  };
  rows.insert(rows.end(), more.begin(), more.end());
  return rows;
}

TEST_CASE("bad inputs: exit status, the whole message, and no output file", "[cli]") {
  const std::vector<BadInput> rows = bad_inputs();
  REQUIRE(rows.size() >= 30);
  for (const BadInput& row : rows) {
    INFO("case: " << row.label << "\n  polyopt " << row.args);
    TempDir dir;
    dir.mkdir("out");
    for (const auto& [name, bytes] : row.files) dir.write(name, bytes);
    const Run r = polyopt(dir, row.args);
    CHECK(r.status == row.status);
    CHECK(r.err == row.err);
    CHECK(r.out.empty());
    CHECK(dir.list("out").empty());
  }
}

// --- b. eval ----------------------------------------------------------------------------------

/// Rays across the pupil and field of the singlet, with fixed seed, including rays outside the
/// stop and steep ones that the lens blocks.
std::string sample_rays(int count) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> pos(-8.0, 8.0), dir(-0.25, 0.25);
  std::string csv = "x,y,dx,dy\n";
  for (int i = 0; i < count; ++i) csv += fmt::format("{},{},{},{}\n", pos(rng), pos(rng), dir(rng), dir(rng));
  csv += "20,0,0,0\n0,0,0.9,0.3\n";  // outside the stop; steep enough to miss the rim
  return csv;
}

struct CsvRow {
  double v[5];
  int valid;
};

std::vector<CsvRow> parse_result_csv(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  REQUIRE(line == "x,y,dx,dy,transmittance,valid");
  std::vector<CsvRow> rows;
  while (std::getline(in, line)) {
    CsvRow row{};
    const char* p = line.c_str();
    for (int k = 0; k < 5; ++k) {
      char* end = nullptr;
      row.v[k] = std::strtod(p, &end);
      REQUIRE(*end == ',');
      p = end + 1;
    }
    row.valid = std::atoi(p);
    rows.push_back(row);
  }
  return rows;
}

TEST_CASE("eval gives the same rows on any number of threads; --verbose splits its time", "[cli]") {
  TempDir dir;
  dir.write("rays.csv", sample_rays(3000));
  std::filesystem::copy_file(source_path("lenses/cooke_triplet.json"), dir / "lens.json");
  const Run one = polyopt(dir, "eval lens.json rays.csv --threads 1 -o one.csv");
  const Run two = polyopt(dir, "eval lens.json rays.csv --threads 2 --verbose -o two.csv");
  const Run all = polyopt(dir, "eval lens.json rays.csv -o all.csv");
  const Run exact1 = polyopt(dir, "eval lens.json rays.csv --exact --threads 1 -o exact1.csv");
  const Run exact3 = polyopt(dir, "eval lens.json rays.csv --exact --threads 3 -o exact3.csv");
  for (const Run* r : {&one, &two, &all, &exact1, &exact3}) REQUIRE(r->status == 0);
  CHECK(one.err.empty());
  CHECK(read_bytes(dir / "one.csv") == read_bytes(dir / "two.csv"));
  CHECK(read_bytes(dir / "one.csv") == read_bytes(dir / "all.csv"));
  CHECK(read_bytes(dir / "exact1.csv") == read_bytes(dir / "exact3.csv"));
  CHECK(parse_result_csv(read_bytes(dir / "one.csv")).size() == 3002);
  INFO(two.err);
  CHECK(two.err.find("polyopt: eval: 3002 rays: parse ") == 0);
  CHECK(two.err.find("(2 threads), write ") != std::string::npos);
  CHECK(two.err.find("; bound by ") != std::string::npos);
  const Run bad = polyopt(dir, "eval lens.json rays.csv --threads -2");
  CHECK(bad.status != 0);
  CHECK(bad.err.find("--threads") != std::string::npos);
}

TEST_CASE("eval of a blob equals eval of its prescription at the same degree", "[cli]") {
  TempDir dir;
  dir.write("rays.csv", sample_rays(300));
  std::filesystem::copy_file(source_path("lenses/cooke_triplet.json"), dir / "lens.json");
  REQUIRE(polyopt(dir, "compile lens.json --degree 7 -o .").status == 0);
  const Run from_blob = polyopt(dir, "eval lens.poly rays.csv -o blob.csv");
  const Run from_json = polyopt(dir, "eval lens.json rays.csv --degree 7 -o json.csv");
  REQUIRE(from_blob.status == 0);
  REQUIRE(from_json.status == 0);
  CHECK(from_blob.err.empty());
  const std::string a = read_bytes(dir / "blob.csv"), b = read_bytes(dir / "json.csv");
  const auto ra = parse_result_csv(a), rb = parse_result_csv(b);
  REQUIRE(ra.size() == 302);
  REQUIRE(rb.size() == ra.size());
  if (a != b) {
    for (std::size_t i = 0; i < ra.size(); ++i) {
      INFO("row " << i + 2);
      REQUIRE(ra[i].valid == rb[i].valid);
      for (int k = 0; k < 5; ++k)
        if (ra[i].valid) CHECK(std::abs(ra[i].v[k] - rb[i].v[k]) <= 1e-12 * std::max(1.0, std::abs(rb[i].v[k])));
    }
  }
  // A different degree gives different numbers (the comparison above is not vacuous).
  REQUIRE(polyopt(dir, "eval lens.json rays.csv --degree 3 -o d3.csv").status == 0);
  CHECK(read_bytes(dir / "d3.csv") != a);
}

TEST_CASE("eval --exact equals the library's exact tracer; blocked rays keep their rows", "[cli]") {
  TempDir dir;
  const std::string rays = sample_rays(300);
  dir.write("rays.csv", rays);
  const std::string lens_path = source_path("lenses/singlet.json");
  const Run r = polyopt(dir, "eval --exact " + shell_quote(lens_path) + " rays.csv");
  REQUIRE(r.status == 0);
  CHECK(r.err.empty());
  const auto rows = parse_result_csv(r.out);

  const Lens lens = load_lens(lens_path);
  std::istringstream in(rays);
  std::string line;
  std::getline(in, line);
  std::size_t i = 0, blocked = 0, passed = 0;
  while (std::getline(in, line)) {
    RayIn ray;
    ray.lambda_nm = lens.wavelength_nm;
    REQUIRE(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &ray.x, &ray.y, &ray.dx, &ray.dy) == 4);
    REQUIRE(i < rows.size());
    const TraceResult t = trace_exact(lens, ray);
    const CsvRow& row = rows[i];
    INFO("row " << i + 2 << ": " << line);
    CHECK(row.valid == (t.valid() ? 1 : 0));
    if (t.valid()) {
      ++passed;
      const double expected[5] = {t.x, t.y, t.dx, t.dy, t.transmittance};
      for (int k = 0; k < 5; ++k)
        CHECK(std::abs(row.v[k] - expected[k]) <= 1e-12 * std::max(1.0, std::abs(expected[k])));
    } else {
      ++blocked;
      for (int k = 0; k < 5; ++k) CHECK(std::isnan(row.v[k]));
    }
    ++i;
  }
  CHECK(i == rows.size());
  CHECK(passed > 50);
  CHECK(blocked > 10);
  CHECK(rows[300].valid == 0);  // outside the stop
  CHECK(rows[301].valid == 0);
}

// --- c. compile outputs and the other subcommands ------------------------------------------------

TEST_CASE("compile outputs are deterministic", "[cli]") {
  TempDir dir;
  dir.mkdir("one");
  dir.mkdir("two");
  const std::string lens = shell_quote(source_path("lenses/achromat.json"));
  REQUIRE(polyopt(dir, "compile " + lens + " --spectral -o one").status == 0);
  REQUIRE(polyopt(dir, "compile " + lens + " --spectral -o two").status == 0);
  CHECK(dir.list("one") == std::vector<std::string>{"achromat.cl", "achromat.poly"});
  CHECK(dir.list("two") == dir.list("one"));
  const std::string poly = read_bytes(dir / "one/achromat.poly"), cl = read_bytes(dir / "one/achromat.cl");
  CHECK(poly.size() > 100);
  CHECK(cl.size() > 100);
  CHECK(poly == read_bytes(dir / "two/achromat.poly"));
  CHECK(cl == read_bytes(dir / "two/achromat.cl"));
}

void check_same(const SparsePoly& a, const SparsePoly& b, const std::string& what) {
  INFO(what);
  CHECK(a.num_vars == b.num_vars);
  CHECK(a.coefficients == b.coefficients);
  CHECK(a.exponents == b.exponents);
}

TEST_CASE("the written blob round-trips to the lens compiled in memory", "[cli]") {
  struct Config {
    const char* lens;
    const char* flags;
    CompileOptions options;
  };
  CompileOptions spectral;
  spectral.degree = 4;
  spectral.spectral = true;
  CompileOptions reverse;
  reverse.degree = 6;
  reverse.reverse = true;
  reverse.lambert = true;
  const Config configs[] = {
      {"singlet", "", CompileOptions{}},
      {"achromat", "--degree 4 --spectral", spectral},
      {"anamorphic", "--degree 6 --reverse --lambert", reverse},
  };
  for (const Config& config : configs) {
    INFO(config.lens << " " << config.flags);
    TempDir dir;
    const std::string path = source_path(std::string("lenses/") + config.lens + ".json");
    REQUIRE(polyopt(dir, "compile " + shell_quote(path) + " " + config.flags + " -o .").status == 0);
    const CompiledLens stored = load_blob(dir / (std::string(config.lens) + ".poly"));
    const CompiledLens memory = compile_lens(load_lens(path), config.options);
    CHECK(stored.name == memory.name);
    CHECK(stored.num_vars == memory.num_vars);
    CHECK(stored.degree == memory.degree);
    CHECK(stored.wavelength_nm == memory.wavelength_nm);
    CHECK(stored.reverse == memory.reverse);
    CHECK(stored.lambert == memory.lambert);
    CHECK(stored.image_distance_mm == memory.image_distance_mm);
    CHECK(stored.output_dir == memory.output_dir);
    for (int k = 0; k < 4; ++k) check_same(stored.main[k], memory.main[k], fmt::format("main {}", k));
    check_same(stored.modulation, memory.modulation, "modulation");
    REQUIRE(stored.apertures.size() == memory.apertures.size());
    for (std::size_t a = 0; a < stored.apertures.size(); ++a) {
      CHECK(stored.apertures[a].surface == memory.apertures[a].surface);
      CHECK(stored.apertures[a].stop == memory.apertures[a].stop);
      CHECK(stored.apertures[a].radius == memory.apertures[a].radius);
      check_same(stored.apertures[a].x, memory.apertures[a].x, fmt::format("aperture {} x", a));
      check_same(stored.apertures[a].y, memory.apertures[a].y, fmt::format("aperture {} y", a));
    }
  }
}

TEST_CASE("bench --json gives every kernel's roofline, its operations counted from the plan", "[cli][pocl]") {
  TempDir dir;
  const std::string path = source_path("lenses/double_gauss_50mm.json");
  const Run r =
      polyopt(dir, "bench --json --rays 20000 --repeat 1 --max-degree 3 --target opencl,c " + shell_quote(path));
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  REQUIRE(j.contains("device_peak"));
  for (const char* key :
       {"polynomial_kernel_float", "exact_kernel_float", "exact_kernel_double", "cpu_evaluate", "c_target_float"}) {
    INFO(key);
    REQUIRE(j.contains(key));
    const nlohmann::json& k = j[key];
    for (const char* field : {"rays_per_second", "fma_per_ray", "other_flops_per_ray", "sqrt_div_per_ray",
                              "flops_per_ray", "bytes_per_ray", "roofline_rays_per_second", "roofline_fraction"})
      REQUIRE(k[field].is_number());
    // The peak it is measured against is one of the calibrations, positive and finite.
    REQUIRE(j["device_peak"].contains(k["peak"].get<std::string>()));
    const nlohmann::json& peak = j["device_peak"][k["peak"].get<std::string>()];
    for (const char* field : {"fma_per_second", "divisions_per_second", "bytes_per_second"}) {
      REQUIRE(peak[field].is_number());
      CHECK(std::isfinite(peak[field].get<double>()));
      CHECK(peak[field].get<double>() > 0);
    }
    // The bound is the least of the three, and the fraction the throughput over it.
    const double bound = k["roofline_rays_per_second"].get<double>();
    const double slots = k["fma_per_ray"].get<double>() + k["other_flops_per_ray"].get<double>();
    CHECK(bound <= peak["fma_per_second"].get<double>() / slots * (1 + 1e-12));
    CHECK(bound <= peak["bytes_per_second"].get<double>() / k["bytes_per_ray"].get<double>() * (1 + 1e-12));
    CHECK(k["roofline_fraction"].get<double>() == Approx(k["rays_per_second"].get<double>() / bound).epsilon(1e-12));
    CHECK(k["flops_per_ray"].get<double>() ==
          Approx(2 * k["fma_per_ray"].get<double>() + k["other_flops_per_ray"].get<double>() +
                 k["sqrt_div_per_ray"].get<double>()));
  }
  // The polynomial kernels' counts are the plan's, as the emitter and the evaluator write it.
  const CompiledLens c = compile_lens(load_lens(path), CompileOptions{});
  const PlanOperations emitted = count_operations(make_eval_plan(c), kEmittedArithmetic);
  const PlanOperations evaluated = count_operations(BatchEvaluator(c).plan(), kEvaluatorArithmetic);
  CHECK(j["polynomial_kernel_float"]["fma_per_ray"].get<double>() == emitted.fma);
  CHECK(j["c_target_float"]["fma_per_ray"].get<double>() == emitted.fma);
  CHECK(j["cpu_evaluate"]["fma_per_ray"].get<double>() == evaluated.fma);
  CHECK(j["polynomial_kernel_float"]["bytes_per_ray"].get<double>() == 44);
  CHECK(j["exact_kernel_float"]["operation_count"] == "estimate");
  CHECK_FALSE(j.contains("ghost_kernels_float"));
}

TEST_CASE("bench --ghosts times every ghost of one program, with its roofline", "[cli][pocl]") {
  TempDir dir;
  const std::string path = source_path("lenses/cooke_triplet.json");
  const Run r =
      polyopt(dir, "bench --json --ghosts --degree 3 --rays 20000 --repeat 1 --max-degree 3 " + shell_quote(path));
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  CompileOptions o;
  o.degree = 3;
  const Lens lens = load_lens(path);
  const std::vector<CompiledGhost> ghosts = compile_ghosts(lens, o);
  REQUIRE(j["ghost_kernels_float"].size() == ghosts.size());
  double seconds = 0;
  for (std::size_t g = 0; g < ghosts.size(); ++g) {
    const nlohmann::json& k = j["ghost_kernels_float"][g];
    CHECK(k["surfaces"] == nlohmann::json{ghosts[g].path.first, ghosts[g].path.second});
    CHECK(k["terms"].get<std::size_t>() == total_terms(ghosts[g].system));
    CHECK(k["rays_per_second"].get<double>() > 0);
    CHECK(k["fma_per_ray"].get<double>() == count_operations(make_eval_plan(ghosts[g].system), kEmittedArithmetic).fma);
    seconds += k["kernel_ms"].get<double>() / 1000;
  }
  CHECK(j["all_ghosts_rays_per_second"].get<double>() == Approx(20000 / seconds).epsilon(1e-9));
}

TEST_CASE("focus --json gives the library's paraxial data", "[cli]") {
  for (const char* name : {"singlet", "anamorphic", "telephoto"}) {
    INFO(name);
    TempDir dir;
    const std::string path = source_path(std::string("lenses/") + name + ".json");
    const Run r = polyopt(dir, "focus --json " + shell_quote(path));
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());
    const nlohmann::json j = nlohmann::json::parse(r.out);
    const Lens lens = load_lens(path);
    const ParaxialData p = paraxial(lens, lens.wavelength_nm);
    const std::pair<const char*, double> expected[] = {
        {"efl_x_mm", p.x.efl},
        {"efl_y_mm", p.y.efl},
        {"bfl_x_mm", p.x.bfl},
        {"bfl_y_mm", p.y.bfl},
        {"image_distance_x_mm", p.x.image_distance},
        {"image_distance_y_mm", p.y.image_distance},
        {"magnification_x", p.x.magnification},
        {"magnification_y", p.y.magnification},
        {"f_number", p.y.f_number},
        {"entrance_pupil_semi_diameter_mm", p.y.entrance_pupil_semi_diameter},
    };
    for (const auto& [key, value] : expected) {
      INFO(key << " expected " << value);
      REQUIRE(j.contains(key));
      if (std::isfinite(value)) {
        REQUIRE(j[key].is_number());
        CHECK(j[key].get<double>() == Approx(value).epsilon(1e-12).margin(1e-12));
      } else {
        CHECK(j[key].is_null());
      }
    }
    CHECK(j["lens"] == lens.name);
    CHECK(j["wavelength_nm"].get<double>() == lens.wavelength_nm);
  }
}

/// polyopt with standard input from dir/`stdin_file`.
Run polyopt_with_input(const TempDir& dir, const std::string& args, const std::string& stdin_file) {
  dir.mkdir(".capture");
  const std::string out = dir / ".capture/stdout", err = dir / ".capture/stderr";
  const std::string command = "cd " + shell_quote(dir.path()) + " && " + shell_quote(POLYOPT_BINARY) + " " + args +
                              " >" + shell_quote(out) + " 2>" + shell_quote(err) + " <" + shell_quote(stdin_file);
  const int rc = std::system(command.c_str());
  Run r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
  r.out = read_bytes(out);
  r.err = read_bytes(err);
  return r;
}

const std::string kPbrtSinglet = "# a singlet\n0 5 0 12.5\n25.75 5.34 1.5168 25.4\n0 0 1 25.4\n";

TEST_CASE("import writes a prescription that every command reads; - is standard input and output", "[cli]") {
  TempDir dir;
  dir.write("singlet.dat", kPbrtSinglet);
  const Run r = polyopt(dir, "import singlet.dat -o singlet.json");
  REQUIRE(r.status == 0);
  CHECK(r.out.empty());
  CHECK(r.err.find("polyopt: imported 3 surfaces of 'a singlet': EFL ") != std::string::npos);
  const Lens lens = load_lens(dir / "singlet.json");
  CHECK(lens.surfaces.size() == 3);
  // The imported file and the JSON it became give the same focus.
  const Run from_json = polyopt(dir, "focus --json singlet.json");
  const Run from_dat = polyopt(dir, "focus --json singlet.dat");
  REQUIRE(from_json.status == 0);
  REQUIRE(from_dat.status == 0);
  CHECK(from_json.out == from_dat.out);
  CHECK(nlohmann::json::parse(from_json.out)["stop_surface"] == 0);
  // Standard input and output.
  const Run piped = polyopt_with_input(dir, "import - --format pbrt -o -", "singlet.dat");
  REQUIRE(piped.status == 0);
  CHECK(nlohmann::json::parse(piped.out)["surfaces"] ==
        nlohmann::json::parse(read_bytes(dir / "singlet.json"))["surfaces"]);
  const Run focus_stdin = polyopt_with_input(dir, "focus --json -", "singlet.json");
  REQUIRE(focus_stdin.status == 0);
  CHECK(focus_stdin.out == from_json.out);
  // eval: rays from standard input, the result on standard output equal to the file's.
  dir.write("rays.csv", kRays);
  const Run to_file = polyopt(dir, "eval singlet.json rays.csv --exact -o out.csv");
  const Run from_stdin = polyopt_with_input(dir, "eval singlet.json - --exact -o -", "rays.csv");
  REQUIRE(to_file.status == 0);
  REQUIRE(from_stdin.status == 0);
  CHECK(from_stdin.out == read_bytes(dir / "out.csv"));
}

TEST_CASE("compile, focus and validate name the stop of a lens without a marked one", "[cli]") {
  TempDir dir;
  dir.write("lens.json", lens_json(kFront + ", " + kBack));
  const Run focus = polyopt(dir, "focus --json lens.json");
  REQUIRE(focus.status == 0);
  CHECK(nlohmann::json::parse(focus.out)["stop_surface"] == 0);
  const Run compile = polyopt(dir, "compile --json lens.json -o .");
  REQUIRE(compile.status == 0);
  CHECK(nlohmann::json::parse(compile.out)["stop_surface"] == 0);
  const Run text = polyopt(dir, "focus lens.json");
  CHECK(text.out.find("aperture stop: surface 0 (the rim that limits the axial beam; no surface is marked stop)") !=
        std::string::npos);
}

// A Herzberger glass (AGF formula 3) of index about 1.6.
const std::string kHerzbergerAgf =
    "CC test catalogue\nNM HZ1 3 0 1.605212 40 0 0\nCD 1.585 0.006 0.0002 -0.002 1e-5 -1e-7\nLD 0.35 2.0\n";

TEST_CASE("--glass-catalog and glass_catalogs: AGF glasses in glass, compile and validate", "[cli][pocl]") {
  TempDir dir;
  dir.write("test.agf", kHerzbergerAgf);
  const Run glass = polyopt(dir, "glass HZ1 --glass-catalog test.agf");
  REQUIRE(glass.status == 0);
  CHECK(glass.out.rfind("TEST:HZ1: n(587.5618 nm) = ", 0) == 0);
  const Run unknown = polyopt(dir, "glass HZ1");
  CHECK(unknown.status == 1);
  // A prescription that names the catalogue, relative to its own directory.
  dir.mkdir("lens");
  dir.write("lens/test.agf", kHerzbergerAgf);
  dir.write("lens/lens.json",
            singlet(R"({"radius": 25.75, "thickness": 5.34, "material": "HZ1", "semi_diameter": 12.7})",
                    R"("glass_catalogs": ["test.agf"], )"));
  const Run compile = polyopt(dir, "compile --json lens/lens.json -o .");
  REQUIRE(compile.status == 0);
  // The exact tracer kernel computes the Herzberger index as the CPU does: the spectral
  // polynomials (the CPU's formula expanded) agree with it as closely as with N-BK7 (6.7 um at
  // this degree); tests/device/exact_device_test.cpp compares the kernel's index ray for ray.
  const Run validate = polyopt(dir, "validate --json --spectral --degree 7 --rays 500 lens/lens.json");
  REQUIRE(validate.status == 0);
  CHECK(nlohmann::json::parse(validate.out)["rms_position_error_um"].get<double>() < 15.0);
  const Run bad = polyopt(dir, "focus lens/lens.json --glass-catalog missing.agf");
  CHECK(bad.status == 1);
  CHECK(bad.err == "polyopt: error: missing.agf: cannot open: No such file or directory\n");
}

TEST_CASE("a Zemax file's GCAT catalogues: beside it, in --glass-catalog-dir, or a clear error", "[cli]") {
  TempDir dir;
  dir.mkdir("lens");
  dir.mkdir("cats");
  // A singlet of the Herzberger glass HZ1 of catalogue TEST, named by GCAT.
  const std::string zmx =
      "MODE SEQ\nNAME gcat singlet\nUNIT MM\nENPD 12.5\nGCAT TEST\nFTYP 0 0 1 1 0 0 0\nYFLN 0 5 0\n"
      "WAVM 1 0.5875618 1\nPWAV 1\nSURF 0\n  DISZ INFINITY\nSURF 1\n  STOP\n  DISZ 5\n  DIAM 6.25\n"
      "SURF 2\n  CURV 0.0388\n  DISZ 5.34\n  GLAS HZ1\n  DIAM 12.7\nSURF 3\n  DISZ 46.3\n  DIAM 12.7\n"
      "SURF 4\n  DISZ 0\n";
  dir.write("lens/lens.zmx", zmx);
  const Run missing = polyopt(dir, "focus lens/lens.zmx");
  CHECK(missing.status == 1);
  CHECK(
      missing.err.rfind("polyopt: error: lens/lens.zmx:19: glass 'HZ1' is in none of the catalogues (GCAT TEST) nor in "
                        "polyopt's built-in catalogue; TEST.agf not found in lens (the file's directory, "
                        "--glass-catalog-dir, POLYOPT_AGF_PATH)",
                        0) == 0);
  dir.write("cats/Test.AGF", kHerzbergerAgf);
  const Run imported = polyopt(dir, "import lens/lens.zmx -o lens.json --glass-catalog-dir cats");
  REQUIRE(imported.status == 0);
  CHECK(imported.err.find("polyopt: warning: GCAT (line 5) TEST: loaded TEST from " + dir.path() +
                          "/cats/Test.AGF\n") != std::string::npos);
  const auto json = nlohmann::json::parse(read_bytes(dir / "lens.json"));
  CHECK(json["glass_catalogs"] == nlohmann::json::array({dir.path() + "/cats/Test.AGF"}));
  CHECK(json["surfaces"][1]["material"] == "TEST:HZ1");
  // The prescription names its catalogue; the lens file finds it with the flag, or beside it.
  const Run from_json = polyopt(dir, "focus --json lens.json");
  const Run from_zmx = polyopt(dir, "focus --json lens/lens.zmx --glass-catalog-dir cats");
  REQUIRE(from_json.status == 0);
  REQUIRE(from_zmx.status == 0);
  CHECK(from_json.out == from_zmx.out);
  dir.write("lens/TEST.agf", kHerzbergerAgf);
  const Run beside = polyopt(dir, "focus --json lens/lens.zmx");
  REQUIRE(beside.status == 0);
  CHECK(beside.out == from_json.out);
}

TEST_CASE("glass looks up an index and lists the catalogue", "[cli]") {
  TempDir dir;
  const Run r = polyopt(dir, "glass N-BK7");
  REQUIRE(r.status == 0);
  const OpticalMaterial bk7("N-BK7");
  CHECK(r.out.rfind(fmt::format("SCHOTT:N-BK7: n(587.5618 nm) = {:.6f}; nd = {:.6f}, vd = {:.2f}; valid {:g} to {:g} "
                                "nm\nabsorption: extinction k from the catalogue's internal transmittance, {} "
                                "wavelengths {:g} to {:g} nm\n",
                                bk7.get_index(587.5618), bk7.nd(), bk7.vd(), bk7.min_lambda_nm(), bk7.max_lambda_nm(),
                                bk7.extinction().size(), bk7.extinction().front().first * 1e3,
                                bk7.extinction().back().first * 1e3),
                    0) == 0);
  CHECK(r.out.find("= 1.516800;") != std::string::npos);
  // The absorption the tracers use, at a few wavelengths.
  CHECK(r.out.find(fmt::format("  400 nm: alpha = {:.4g} /mm, internal transmittance over 10 mm {:.4f}\n",
                               bk7.absorption_coefficient(400.0), bk7.internal_transmittance(400.0, 10.0))) !=
        std::string::npos);
  // A glass the catalogue gives no absorption data for.
  const Run clear = polyopt(dir, "glass OHARA:BSL7");
  REQUIRE(clear.status == 0);
  CHECK(clear.out.find("absorption: no extinction data in the catalogue; taken as transparent (alpha = 0)\n") !=
        std::string::npos);

  const Run at = polyopt(dir, "glass SCHOTT:N-BK7 --wavelength 486.1327");
  REQUIRE(at.status == 0);
  CHECK(at.out.find(fmt::format("n(486.1327 nm) = {:.6f}", bk7.get_index(486.1327))) != std::string::npos);

  const Run unknown = polyopt(dir, "glass N-BK8");
  CHECK(unknown.status == 1);
  CHECK(unknown.err == "polyopt: error: unknown glass 'N-BK8' (did you mean 'N-BK7', 'N-BK10', 'N-BAK1'?)\n");

  const Run list = polyopt(dir, "glass --list");
  REQUIRE(list.status == 0);
  const auto lines = std::count(list.out.begin(), list.out.end(), '\n');
  CHECK(lines > 1500);
  CHECK(list.out.find("SCHOTT:N-BK7\tnd 1.516800") != std::string::npos);
}

TEST_CASE("validate reports JSON and fails a limit it cannot meet", "[cli][pocl]") {
  TempDir dir;
  const std::string lens = shell_quote(source_path("lenses/singlet.json"));
  const Run r = polyopt(dir, "validate " + lens + " --rays 500 --json");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* key :
       {"lens", "degree", "variables", "precision", "device", "rays", "valid_exact", "valid_poly",
        "vignetting_agreement", "rms_position_error_um", "max_position_error_um", "terms", "field_points",
        "dropped_field_points", "dropped_field_fractions", "pupil_rays", "dropped_pupil_rays"})
    CHECK(j.contains(key));
  CHECK(j["degree"] == 5);
  CHECK(j["dropped_field_points"] == 0);
  CHECK(j["pupil_rays"].get<int>() - j["dropped_pupil_rays"].get<int>() == j["rays"].get<int>());
  CHECK(j["precision"] == "float");
  CHECK(j["valid_poly"].get<int>() > 0);

  const Run fail = polyopt(dir, "validate " + lens + " --rays 500 --max-rms-um 0");
  CHECK(fail.status == 1);
  CHECK(fail.err == fmt::format("polyopt: error: {}: RMS position error (um) {:.4g} exceeds 0\n",
                                source_path("lenses/singlet.json"), j["rms_position_error_um"].get<double>()));
}

TEST_CASE("compile --ghosts stores every ghost in the blob and lists them; validate --ghosts checks each",
          "[cli][pocl]") {
  TempDir dir;
  const std::string lens = shell_quote(source_path("lenses/singlet.json"));
  const Run r = polyopt(dir, "compile " + lens + " --ghosts --json --degree 3");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const Lens singlet_lens = load_lens(source_path("lenses/singlet.json"));
  const auto paths = ghost_paths(singlet_lens);
  REQUIRE(j["ghosts"].size() == paths.size());
  // The blob carries them, in the listed order, with the listed intensities.
  const CompiledLens blob = load_blob(dir / "singlet.poly");
  REQUIRE(blob.ghosts.size() == paths.size());
  for (std::size_t k = 0; k < paths.size(); ++k) {
    const nlohmann::json& g = j["ghosts"][k];
    CHECK(g["ghost"] == k);
    CHECK(g["surfaces"] == nlohmann::json{paths[k].first, paths[k].second});
    CHECK(g["intensity"].get<double>() > 0);
    CHECK(g["intensity"].get<double>() == blob.ghosts[k].intensity);
    CHECK(g["terms"].get<std::size_t>() == total_terms(blob.ghosts[k].system));
    CHECK(blob.ghosts[k].path.first == paths[k].first);
    CHECK(blob.ghosts[k].path.second == paths[k].second);
  }
  CHECK(j["outputs"] == nlohmann::json{"./singlet.poly", "./singlet.cl"});  // no file per ghost
  const Run bad = polyopt(dir, "compile " + lens + " --max-ghosts 2");
  CHECK(bad.status == 1);
  CHECK(bad.err == "polyopt: error: --max-ghosts: needs --ghosts\n");

  const Run v = polyopt(dir, "validate " + lens + " --ghosts --json --rays 500 --degree 3");
  INFO(v.err);
  REQUIRE(v.status == 0);
  const nlohmann::json vj = nlohmann::json::parse(v.out);
  REQUIRE(vj["ghosts"].size() == paths.size());
  for (const auto& g : vj["ghosts"]) {
    CHECK(g.contains("rms_position_error_um"));
    CHECK(g["surfaces"].size() == 2);
  }
}

// --- d. interruption --------------------------------------------------------------------------

TEST_CASE("an interrupted eval leaves neither its output nor a temporary file", "[cli]") {
  TempDir dir;
  dir.mkdir("out");
  dir.write("lens.json", singlet());
  {
    // Two million rays, enough for several seconds of work.
    std::ofstream rays(dir / "rays.csv");
    rays << "x,y,dx,dy\n";
    std::string chunk;
    for (int i = 0; i < 1000; ++i) chunk += fmt::format("{},{},0.01,-0.02\n", (i % 50) * 0.1, (i % 37) * 0.1);
    for (int i = 0; i < 2000; ++i) rays << chunk;
  }
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    if (::chdir(dir.path().c_str()) != 0) ::_exit(127);
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    ::execl(POLYOPT_BINARY, "polyopt", "eval", "lens.json", "rays.csv", "-o", "out/OUT.csv",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait until the output is being streamed: its temporary file exists and has grown.
  bool streaming = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!streaming && std::chrono::steady_clock::now() < deadline) {
    for (const auto& name : dir.list("out"))
      if (name.rfind("OUT.csv.tmp.", 0) == 0 && fs::file_size(dir / ("out/" + name)) > 100000) streaming = true;
    if (!streaming) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::kill(pid, SIGINT);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(streaming);
  INFO("status " << status);
  // Interrupted, not finished: exit 130 from the handler (or death by the signal itself).
  CHECK(((WIFEXITED(status) && WEXITSTATUS(status) == 130) || (WIFSIGNALED(status) && WTERMSIG(status) == SIGINT)));
  CHECK(dir.list("out").empty());
}

// --- sample and render ------------------------------------------------------------------------

/// The rows of a CSV output under `header`, each with as many fields as the header has.
std::vector<std::vector<std::string>> csv_rows(const std::string& text, const std::string& header) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  REQUIRE(line == header);
  const auto columns = static_cast<std::size_t>(std::count(header.begin(), header.end(), ',') + 1);
  std::vector<std::vector<std::string>> out;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    REQUIRE(f.size() == columns);
    out.push_back(f);
  }
  return out;
}

TEST_CASE("sample: the rays found land on the sensor points through the exact lens; --exact agrees", "[cli]") {
  TempDir dir;
  dir.write("lens.json", singlet());
  dir.write("pts.csv", "x,y,u,v\n0,0,0,0\n1,-0.5,0.5,0.5\n-2,1,-0.9,0.1\n60,0,0,0\n");
  const Run poly = polyopt(dir, "sample lens.json pts.csv --degree 9");
  const Run exact = polyopt(dir, "sample lens.json pts.csv --exact");
  REQUIRE(poly.status == 0);
  REQUIRE(exact.status == 0);
  const std::string header = "x,y,dx,dy,weight,valid,iterations,reason";
  const auto p = csv_rows(poly.out, header), e = csv_rows(exact.out, header);
  REQUIRE(p.size() == 4);
  REQUIRE(e.size() == 4);
  for (int i = 0; i < 3; ++i) {
    INFO("row " << i);
    CHECK(p[i][5] == "1");
    CHECK(e[i][5] == "1");
    CHECK(p[i][7] == "converged");
    for (int k = 0; k < 5; ++k)
      CHECK(std::abs(std::stod(p[i][k]) - std::stod(e[i][k])) < 1e-3 * (1 + std::abs(std::stod(e[i][k]))));
  }
  // Far outside the image circle: no ray, weight 0, a reason.
  CHECK(p[3][5] == "0");
  CHECK(p[3][4] == "0");
  CHECK(p[3][7] != "converged");
}

TEST_CASE("sample --from-object: light tracing lands where the exact light tracing does", "[cli]") {
  TempDir dir;
  dir.write("lens.json", singlet());
  dir.write("pts.csv", "x,y,u,v\n0,0,0,0\n0.05,-0.02,0.5,0.5\n0.1,0,-0.9,0.1\n");
  for (const char* distance : {"infinity", "2000"}) {
    INFO("--from-object " << distance);
    const Run poly = polyopt(dir, std::string("sample lens.json pts.csv --degree 9 --from-object ") + distance);
    const Run exact = polyopt(dir, std::string("sample lens.json pts.csv --exact --from-object ") + distance);
    REQUIRE(poly.status == 0);
    REQUIRE(exact.status == 0);
    const std::string header = "x,y,dx,dy,sensor_x,sensor_y,weight,valid,iterations,reason";
    const auto p = csv_rows(poly.out, header), e = csv_rows(exact.out, header);
    REQUIRE(p.size() == 3);
    REQUIRE(e.size() == 3);
    for (int i = 0; i < 3; ++i) {
      INFO("row " << i);
      REQUIRE(p[i][7] == "1");
      REQUIRE(e[i][7] == "1");
      // The ray, the landing point (mm) and the weight: the polynomials' error at degree 9.
      for (int k = 0; k < 7; ++k)
        CHECK(std::abs(std::stod(p[i][k]) - std::stod(e[i][k])) < 1e-3 * (1 + std::abs(std::stod(e[i][k]))));
    }
  }
}

TEST_CASE("render: the device, the CPU reference and a scene file", "[cli]") {
  TempDir dir;
  dir.write("lens.json", singlet());
  dir.write("s.json", R"({"planes": [{"distance_mm": 5000, "size_mm": [4000, 4000], "radiance": [0.5, 0.2, 0.1]}],
                          "lights": [{"distance_mm": 3000, "radius_mm": 100, "radiance": 4}]})");
  const Run device = polyopt(dir, "render lens.json --scene s.json --width 24 --spp 2 --double --raw d.pfm");
  REQUIRE(device.status == 0);
  CHECK(device.err.find("in the kernel) on ") != std::string::npos);
  const Run cpu = polyopt(dir, "render lens.json --scene s.json --width 24 --spp 2 --cpu --raw c.pfm");
  REQUIRE(cpu.status == 0);
  CHECK(cpu.err.find("on the CPU") != std::string::npos);
  // The same samples in double on both: the same picture to the Newton tolerance.
  CHECK(polyopt(dir, "render --compare c.pfm d.pfm --max-rms 1e-6").status == 0);
}

TEST_CASE("render: PNG and PFM of the same picture; --compare of a render with itself", "[cli]") {
  TempDir dir;
  dir.write("lens.json", singlet());
  const Run r = polyopt(dir, "render lens.json --width 24 --spp 2 -o a.png --raw a.pfm");
  REQUIRE(r.status == 0);
  const std::string png = read_bytes(dir / "a.png");
  REQUIRE(png.size() > 8);
  CHECK(png.substr(1, 3) == "PNG");
  const Run c = polyopt(dir, "render --compare a.pfm a.pfm --max-rms 0");
  CHECK(c.status == 0);
  CHECK(c.out.find("rms 0 ") != std::string::npos);
  // A different seed, a different picture: above a zero --max-rms, exit 1.
  REQUIRE(polyopt(dir, "render lens.json --width 24 --spp 2 --seed 7 --raw b.pfm").status == 0);
  CHECK(polyopt(dir, "render --compare a.pfm b.pfm --max-rms 0").status == 1);
}

}  // namespace
