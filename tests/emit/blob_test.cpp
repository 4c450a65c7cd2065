#include "emit/blob.h"

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <regex>
#include <tuple>
#include <string>
#include <vector>

#include "base/error.h"
#include "compile/prescription.h"
#include "compile/sampling.h"

// The renderers' reader, compiled into this test (static, so it cannot clash with the library's).
#define POLYOPT_BLOB_IMPLEMENTATION
#define POLYOPT_BLOB_STATIC
#include "polyopt_blob.h"

namespace polyopt {
namespace {

struct Term {
  double c;
  std::vector<int> e;
};

SparsePoly make_poly(int num_vars, const std::vector<Term>& terms) {
  SparsePoly p;
  p.num_vars = num_vars;
  for (const Term& t : terms) {
    p.coefficients.push_back(t.c);
    for (int v = 0; v < num_vars; ++v)
      p.exponents.push_back(static_cast<std::uint8_t>(v < int(t.e.size()) ? t.e[v] : 0));
  }
  return p;
}

// A small hand-made lens: a thin lens of focal length ~50 mm with some third-order terms, two
// apertures; with 5 variables a little dispersion.
CompiledLens sample_lens(int num_vars) {
  const bool s = num_vars == 5;
  CompiledLens lens;
  lens.name = s ? "Sample 50mm f/2 (spectral)" : "Sample 50mm f/2";
  lens.num_vars = num_vars;
  lens.degree = 3;
  lens.wavelength_nm = 587.5618;
  lens.reverse = s;
  lens.lambert = true;
  lens.image_distance_mm = 48.25;
  lens.output_dir = s ? -1 : 1;
  lens.main[0] = make_poly(num_vars, {{0.02, {1}},
                                      {48.0, {0, 0, 1}},
                                      {-1.5e-4, {3}},
                                      {2.5e-4, {1, 2}},
                                      {0.75, {1, 0, 2}},
                                      s ? Term{1e-4, {1, 0, 0, 0, 1}} : Term{0.5, {1, 0, 0, 2}}});
  lens.main[1] = make_poly(
      num_vars, {{0.02, {0, 1}}, {48.0, {0, 0, 0, 1}}, {-1.5e-4, {0, 3}}, {2.5e-4, {2, 1}}, {0.75, {0, 1, 0, 2}}});
  lens.main[2] = make_poly(num_vars, {{-0.02, {1}}, {0.04, {0, 0, 1}}, {3e-6, {3}}, {-1e-5, {1, 0, 2}}});
  lens.main[3] = make_poly(num_vars, {{-0.02, {0, 1}}, {0.04, {0, 0, 0, 1}}, {3e-6, {0, 3}}, {-1e-5, {0, 1, 0, 2}}});
  lens.modulation =
      make_poly(num_vars, {{0.92, {}}, {-1e-3, {2}}, {-1e-3, {0, 2}}, {-0.3, {0, 0, 2}}, {-0.3, {0, 0, 0, 2}}});
  Aperture stop;
  stop.surface = 2;
  stop.stop = true;
  stop.radius = 4.0;
  stop.x = make_poly(num_vars, {{1.0, {1}}, {10.0, {0, 0, 1}}, {1e-4, {1, 2}}});
  stop.y = make_poly(num_vars, {{1.0, {0, 1}}, {10.0, {0, 0, 0, 1}}, {1e-4, {0, 1, 2}}});
  Aperture rim;
  rim.surface = 4;
  rim.radius = 6.5;
  rim.x = make_poly(num_vars, {{0.9, {1}}, {20.0, {0, 0, 1}}, {-2e-4, {3}}});
  rim.y = make_poly(num_vars, {{0.9, {0, 1}}, {20.0, {0, 0, 0, 1}}, {-2e-4, {0, 3}}});
  lens.apertures = {stop, rim};
  return lens;
}

// The smallest interesting blob: every byte position of it is corrupted in turn.
CompiledLens tiny_lens() {
  CompiledLens lens;
  lens.name = "t";
  lens.num_vars = 4;
  lens.degree = 2;
  lens.main[0] = make_poly(4, {{1.0, {1}}, {2.0, {0, 0, 1}}});
  lens.main[1] = make_poly(4, {{1.0, {0, 1}}});
  lens.main[2] = make_poly(4, {{0.5, {0, 0, 1}}});
  lens.main[3] = make_poly(4, {{0.5, {0, 0, 0, 1}}});
  lens.modulation = make_poly(4, {{1.0, {}}, {-0.25, {2}}});
  Aperture stop;
  stop.surface = 1;
  stop.stop = true;
  stop.radius = 2;
  stop.x = make_poly(4, {{1.0, {1}}});
  stop.y = make_poly(4, {{1.0, {0, 1}}});
  lens.apertures = {stop};
  return lens;
}

void require_equal(const CompiledLens& a, const CompiledLens& b) {
  CHECK(a.name == b.name);
  CHECK(a.num_vars == b.num_vars);
  CHECK(a.degree == b.degree);
  CHECK(a.wavelength_nm == b.wavelength_nm);
  CHECK(a.reverse == b.reverse);
  CHECK(a.lambert == b.lambert);
  CHECK(a.image_distance_mm == b.image_distance_mm);
  CHECK(a.output_dir == b.output_dir);
  CHECK(a.input.pupil_angle == b.input.pupil_angle);
  CHECK(a.input.pupil_mm == b.input.pupil_mm);
  CHECK(a.input.rim_stretch == b.input.rim_stretch);
  CHECK(a.input.rim_mm == b.input.rim_mm);
  for (int i = 0; i < 4; ++i) CHECK(a.main[i] == b.main[i]);
  CHECK(a.modulation == b.modulation);
  REQUIRE(a.apertures.size() == b.apertures.size());
  for (std::size_t i = 0; i < a.apertures.size(); ++i) {
    CHECK(a.apertures[i].surface == b.apertures[i].surface);
    CHECK(a.apertures[i].stop == b.apertures[i].stop);
    CHECK(a.apertures[i].radius == b.apertures[i].radius);
    CHECK(a.apertures[i].obscuration == b.apertures[i].obscuration);
    CHECK(a.apertures[i].x == b.apertures[i].x);
    CHECK(a.apertures[i].y == b.apertures[i].y);
  }
  REQUIRE(a.ghosts.size() == b.ghosts.size());
  for (std::size_t g = 0; g < a.ghosts.size(); ++g) {
    INFO("ghost " << g);
    CHECK(a.ghosts[g].path.first == b.ghosts[g].path.first);
    CHECK(a.ghosts[g].path.second == b.ghosts[g].path.second);
    CHECK(a.ghosts[g].intensity == b.ghosts[g].intensity);
    require_equal(a.ghosts[g].system, b.ghosts[g].system);
  }
}

// sample_lens with two ghosts: systems of their own (the sample's polynomials, scaled so that
// each ghost differs from the lens and from the other), as compile --ghosts stores them.
CompiledLens lens_with_ghosts(int num_vars) {
  CompiledLens lens = sample_lens(num_vars);
  const int paths[2][2] = {{3, 1}, {4, 0}};
  for (int g = 0; g < 2; ++g) {
    CompiledGhost ghost;
    ghost.path = {paths[g][0], paths[g][1]};
    ghost.intensity = g == 0 ? 1.5e-3 : 2.25e-5;
    ghost.system = sample_lens(num_vars);
    ghost.system.name = fmt::format("ghost {}-{}", paths[g][0], paths[g][1]);
    for (SparsePoly& p : ghost.system.main)
      for (double& c : p.coefficients) c *= g == 0 ? -0.5 : 1.25;
    for (double& c : ghost.system.modulation.coefficients) c *= ghost.intensity;
    ghost.system.apertures.pop_back();  // the rim
    lens.ghosts.push_back(std::move(ghost));
  }
  return lens;
}

std::string error_of(const std::string& bytes) {
  try {
    read_blob(bytes, "lens.poly");
  } catch (const Error& e) {
    CHECK(e.where() == "lens.poly");
    return e.what();
  }
  return "(no error)";
}

// The frame messages of docs/blob-format.md (steps 1 to 6).
bool is_frame_message(const std::string& m) {
  static const std::regex frame(
      "lens\\.poly: (not a polyopt blob \\(bad magic\\)"
      "|truncated: expected (at least )?[0-9]+ bytes, got [0-9]+"
      "|trailing data: expected [0-9]+ bytes, got [0-9]+"
      "|blob format version [0-9]+ is not supported \\(this polyopt reads versions 3 to 6\\)"
      "|unsupported byte order \\(mark 0x[0-9a-f]{8}; this polyopt reads little-endian blobs\\)"
      "|length [0-9]+ is below the smallest blob \\(76 bytes\\)"
      "|checksum mismatch \\(the file is damaged\\))");
  return std::regex_match(m, frame);
}

void put_u32(std::string& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<char>(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_u64(std::string& b, std::size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + i] = static_cast<char>(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_f64(std::string& b, std::size_t at, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  put_u64(b, at, bits);
}
std::uint32_t get_u32(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t(static_cast<std::uint8_t>(b[at + i])) << (8 * i);
  return v;
}

// Fixes the length field and the checksum after an edit, so the content checks are reached.
std::string reseal(std::string b) {
  put_u64(b, 16, b.size());
  const std::uint64_t sum = polyopt_blob_fnv1a64(b.data(), b.size() - 8);
  put_u64(b, b.size() - 8, sum);
  return b;
}

// `lens`'s blob relabelled as format `version`: an older reader's view of the same bytes.
std::string as_version(const CompiledLens& lens, std::uint32_t version) {
  std::string b = write_blob(lens);
  put_u32(b, 8, version);
  return reseal(b);
}

// An older version's blob `old` reads as `lens`, in the library and in the C reader, and is
// rewritten as the current version.
void require_reads_as(const std::string& old, std::uint32_t version, const CompiledLens& lens) {
  require_equal(read_blob(old, "lens.poly"), lens);
  polyopt_blob blob;
  char message[POLYOPT_BLOB_MESSAGE_SIZE];
  REQUIRE(polyopt_blob_read(old.data(), old.size(), &blob, message, sizeof message) == POLYOPT_BLOB_OK);
  CHECK(blob.version == version);
  CHECK(blob.num_ghosts == 0);
  polyopt_blob_free(&blob);
  CHECK(get_u32(write_blob(read_blob(old, "lens.poly")), 8) == kBlobFormatVersion);
}

// The reference: SparsePoly::evaluate and the blocking rules of docs/blob-format.md.
int reference_trace(const CompiledLens& lens, const double in[5], double out[4], double* t) {
  double x[5] = {in[0], in[1], in[2], in[3], in[4] - lens.wavelength_nm};
  bool pass = true;
  for (int v = 0; v < lens.num_vars; ++v) pass = pass && std::isfinite(x[v]);
  pass = pass && x[2] * x[2] + x[3] * x[3] < 1;
  if (pass && lens.input.pupil_angle) {  // the fit's variables, as docs/blob-format.md spells them
    const double s = std::hypot(in[2], in[3]), dz = std::sqrt(1 - s * s);
    const double g = s > 1e-4 ? std::asin(s) / s : 1 + s * s / 6;
    x[0] = in[0] + lens.input.pupil_mm * in[2] / dz;
    x[1] = in[1] + lens.input.pupil_mm * in[3] / dz;
    x[2] = g * in[2];
    x[3] = g * in[3];
    if (lens.input.stretched()) {  // (x~, y~) to the squared radius t a^2, q = (1 + b) t - b t^2
      const double a = lens.input.rim_mm, b = lens.input.rim_stretch, q = (x[0] * x[0] + x[1] * x[1]) / (a * a);
      const double k = std::sqrt(2 / ((1 + b) + std::sqrt(std::max((1 + b) * (1 + b) - 4 * b * q, 0.0))));
      x[0] *= k;
      x[1] *= k;
    }
  }
  for (const Aperture& ap : lens.apertures) {
    if (!pass) break;
    const double px = ap.x.evaluate(x), py = ap.y.evaluate(x), r2 = px * px + py * py;
    pass = r2 <= ap.radius * ap.radius && (ap.obscuration == 0 || r2 >= ap.obscuration * ap.obscuration);
  }
  for (int i = 0; i < 4; ++i) out[i] = lens.main[i].evaluate(x);
  *t = lens.modulation.evaluate(x);
  for (int i = 0; i < 4; ++i) pass = pass && std::isfinite(out[i]);
  pass = pass && std::isfinite(*t) && out[2] * out[2] + out[3] * out[3] < 1;
  if (!pass) {
    for (int i = 0; i < 4; ++i) out[i] = NAN;
    *t = NAN;
  }
  return pass;
}

}  // namespace

TEST_CASE("blob: round trip keeps every stored field", "[blob]") {
  for (int nv : {4, 5}) {
    INFO("num_vars " << nv);
    CompiledLens lens = sample_lens(nv);
    lens.compile_seconds = 1.5;  // not stored
    const std::string bytes = write_blob(lens);
    require_equal(read_blob(bytes, "lens.poly"), lens);
    CHECK(read_blob(bytes, "x").compile_seconds == 0);
    // Writing is deterministic, and reading then writing gives the same bytes.
    CHECK(write_blob(lens) == bytes);
    CHECK(write_blob(read_blob(bytes, "lens.poly")) == bytes);
  }
}

TEST_CASE("blob: the header layout of docs/blob-format.md", "[blob]") {
  const CompiledLens lens = sample_lens(5);
  const std::string b = write_blob(lens);
  CHECK(b.compare(0, 8, std::string("POLYOPT\0", 8)) == 0);
  CHECK(get_u32(b, 8) == 6);
  CHECK(b.compare(12, 4, "\x04\x03\x02\x01") == 0);
  CHECK(get_u32(b, 16) == b.size());
  CHECK(get_u32(b, 20) == 0);
  CHECK(get_u32(b, 24) == 5);
  CHECK(get_u32(b, 28) == 3);
  CHECK(get_u32(b, 32) == 3);  // reverse | lambert
  CHECK(get_u32(b, 36) == 2);
  CHECK(get_u32(b, 64) == lens.name.size());
  CHECK(b.compare(68, lens.name.size(), lens.name) == 0);
  // The main x polynomial follows the name: term count, coefficients, exponents.
  const std::size_t at = 68 + lens.name.size();
  CHECK(get_u32(b, at) == lens.main[0].num_terms());
  double c0;
  std::memcpy(&c0, b.data() + at + 4, 8);  // this test host is little-endian
  CHECK(c0 == lens.main[0].coefficients[0]);
  CHECK(b.compare(at + 4 + 8 * lens.main[0].num_terms(), lens.main[0].exponents.size(),
                  std::string(lens.main[0].exponents.begin(), lens.main[0].exponents.end())) == 0);
  // The total size follows from the terms.
  std::size_t terms = lens.modulation.num_terms();
  for (const SparsePoly& p : lens.main) terms += p.num_terms();
  for (const Aperture& ap : lens.apertures) terms += ap.x.num_terms() + ap.y.num_terms();
  CHECK(b.size() == 68 + lens.name.size() + 5 * 4 + lens.apertures.size() * 24 + terms * (8 + 5) + 8);
  // An empty lens is the smallest blob.
  CompiledLens empty;
  CHECK(write_blob(empty).size() == 96);
}

TEST_CASE("blob: FNV-1a 64 test vectors", "[blob]") {
  CHECK(polyopt_blob_fnv1a64("", 0) == 0xcbf29ce484222325ull);
  CHECK(polyopt_blob_fnv1a64("a", 1) == 0xaf63dc4c8601ec8cull);
  CHECK(polyopt_blob_fnv1a64("foobar", 6) == 0x85944171f73967e8ull);
}

TEST_CASE("blob: the frame errors have the documented texts", "[blob]") {
  const std::string good = write_blob(sample_lens(4));
  const std::string n = std::to_string(good.size());

  std::string b = good;
  b[0] = 'X';
  CHECK(error_of(b) == "lens.poly: not a polyopt blob (bad magic)");
  CHECK(error_of("GIF89a....") == "lens.poly: not a polyopt blob (bad magic)");
  CHECK(error_of("") == "lens.poly: truncated: expected at least 24 bytes, got 0");
  CHECK(error_of(good.substr(0, 5)) == "lens.poly: truncated: expected at least 24 bytes, got 5");

  b = good;
  put_u32(b, 8, 7);
  CHECK(error_of(b) == "lens.poly: blob format version 7 is not supported (this polyopt reads versions 3 to 6)");
  b = good;
  put_u32(b, 8, 2);
  CHECK(error_of(b) == "lens.poly: blob format version 2 is not supported (this polyopt reads versions 3 to 6)");
  b = good;
  put_u32(b, 12, 0x04030201);  // a big-endian writer
  CHECK(error_of(b) == "lens.poly: unsupported byte order (mark 0x04030201; this polyopt reads little-endian blobs)");

  CHECK(error_of(good.substr(0, good.size() - 1)) ==
        "lens.poly: truncated: expected " + n + " bytes, got " + std::to_string(good.size() - 1));
  CHECK(error_of(good + "x") ==
        "lens.poly: trailing data: expected " + n + " bytes, got " + std::to_string(good.size() + 1));
  b = good.substr(0, 40);
  put_u64(b, 16, 40);
  CHECK(error_of(b) == "lens.poly: length 40 is below the smallest blob (76 bytes)");
  b = good;
  b[100] ^= 1;
  CHECK(error_of(b) == "lens.poly: checksum mismatch (the file is damaged)");
}

TEST_CASE("blob: every corrupted byte is refused with a documented message", "[blob]") {
  const std::string good = write_blob(tiny_lens());
  REQUIRE(good.size() < 400);
  for (std::size_t i = 0; i < good.size(); ++i) {
    for (unsigned flip : {0x01u, 0x80u, 0xffu}) {
      std::string b = good;
      b[i] = static_cast<char>(static_cast<unsigned char>(b[i]) ^ flip);
      const std::string m = error_of(b);
      INFO("byte " << i << " ^ " << flip << ": " << m);
      CHECK(is_frame_message(m));
      // The renderers' reader refuses it with the same text.
      polyopt_blob c;
      char message[POLYOPT_BLOB_MESSAGE_SIZE];
      CHECK(polyopt_blob_read(b.data(), b.size(), &c, message, sizeof message) != POLYOPT_BLOB_OK);
      CHECK("lens.poly: " + std::string(message) == m);
      CHECK(c.storage == nullptr);
    }
  }
}

TEST_CASE("blob: truncation at every length is refused", "[blob]") {
  const std::string good = write_blob(tiny_lens());
  for (std::size_t n = 0; n < good.size(); ++n) {
    const std::string m = error_of(good.substr(0, n));
    INFO("length " << n << ": " << m);
    CHECK(std::regex_match(m, std::regex("lens\\.poly: truncated: expected (at least 24|" +
                                         std::to_string(good.size()) + ") bytes, got " + std::to_string(n))));
  }
}

TEST_CASE("blob: content errors name the field and the value", "[blob]") {
  const CompiledLens lens = tiny_lens();  // name "t": main x's term count at 69
  const std::string good = write_blob(lens);
  const std::size_t main_x = 69, coefficients = main_x + 4, exponents = coefficients + 2 * 8;
  auto patched = [&](auto edit) {
    std::string b = good;
    edit(b);
    return error_of(reseal(b));
  };
  CHECK(patched([](std::string& b) { put_u32(b, 24, 6); }) == "lens.poly: variable count 6 is not supported (4 or 5)");
  CHECK(patched([](std::string& b) { put_u32(b, 28, 0); }) == "lens.poly: degree 0 is out of range (1 to 15)");
  CHECK(patched([](std::string& b) { put_u32(b, 28, 16); }) == "lens.poly: degree 16 is out of range (1 to 15)");
  // A pupil-and-angle flag promises a distance the blob does not have.
  CHECK(patched([](std::string& b) { put_u32(b, 32, 8); }) ==
        "lens.poly: the content ends inside the pupil distance (at byte 221)");
  CHECK(patched([](std::string& b) { put_u32(b, 32, 64); }) ==
        "lens.poly: unknown flags 0x40 (reverse 0x1, lambert 0x2, fitted 0x4, pupil and angle 0x8, ghosts 0x10, rim "
        "stretch 0x20)");
  CHECK(patched([](std::string& b) { put_u32(b, 32, 8 | 32); }) ==
        "lens.poly: the content ends inside the pupil distance (at byte 221)");
  // A ghost flag promises a ghost section the blob does not have.
  CHECK(patched([](std::string& b) { put_u32(b, 32, 16); }) ==
        "lens.poly: the content ends inside the ghost count (at byte " + std::to_string(good.size() - 8) + ")");
  CHECK(patched([](std::string& b) { put_u32(b, 36, 1000); }) ==
        "lens.poly: aperture count 1000 does not fit in the " + std::to_string(good.size() - 76) + " bytes of content");
  CHECK(patched([](std::string& b) { put_u32(b, 36, 2); }) ==
        "lens.poly: the content ends inside aperture 1 (at byte " + std::to_string(good.size() - 8) + ")");
  CHECK(patched([](std::string& b) { put_u32(b, 36, 0); }) == "lens.poly: 48 unexpected bytes after the last aperture");
  CHECK(patched([](std::string& b) { put_f64(b, 40, NAN); }) ==
        "lens.poly: lambda0 nan nm is not a positive finite wavelength");
  CHECK(patched([](std::string& b) { put_f64(b, 40, -550); }) ==
        "lens.poly: lambda0 -550 nm is not a positive finite wavelength");
  CHECK(patched([](std::string& b) { put_f64(b, 48, INFINITY); }) == "lens.poly: image distance inf mm is not finite");
  CHECK(patched([](std::string& b) { put_f64(b, 56, 0.5); }) == "lens.poly: output direction 0.5 is neither 1 nor -1");
  CHECK(patched([](std::string& b) { put_u32(b, 64, 1000000); }) ==
        "lens.poly: name length 1000000 does not fit in the remaining " + std::to_string(good.size() - 76) + " bytes");
  CHECK(patched([](std::string& b) { b[68] = '\0'; }) == "lens.poly: the name contains a NUL byte");
  CHECK(patched([](std::string& b) { put_u32(b, 69, 0xffffffffu); }) ==
        "lens.poly: main x: term count 4294967295 does not fit in the remaining " +
            std::to_string(good.size() - 8 - 73) + " bytes");
  CHECK(patched([&](std::string& b) { put_f64(b, coefficients + 8, NAN); }) ==
        "lens.poly: main x term 1: coefficient nan is not finite");
  CHECK(patched([&](std::string& b) { put_f64(b, coefficients, -INFINITY); }) ==
        "lens.poly: main x term 0: coefficient -inf is not finite");
  CHECK(patched([&](std::string& b) { b[exponents + 4 + 3] = 2; }) ==
        "lens.poly: main x term 1: exponents sum to 3, above the degree 2");
  CHECK(patched([&](std::string& b) { b[exponents + 4 + 3] = static_cast<char>(255); }) ==
        "lens.poly: main x term 1: exponents sum to 256, above the degree 2");
  CHECK(patched([&](std::string& b) {
          for (int v = 0; v < 4; ++v) b[exponents + 4 + v] = b[exponents + v];
        }) == "lens.poly: main x term 1: repeats the exponents of an earlier term");
  // The aperture fields are at the end: surface, flags, radius, x (1 term), y (1 term), checksum.
  const std::size_t ap = good.size() - 8 - 2 * (4 + 8 + 4) - 16;
  CHECK(patched([&](std::string& b) { put_u32(b, ap, 0xffffffffu); }) ==
        "lens.poly: aperture 0: surface index 4294967295 is out of range");
  CHECK(patched([&](std::string& b) { put_u32(b, ap + 4, 5); }) ==
        "lens.poly: aperture 0: unknown flags 0x5 (stop 0x1, obscured 0x2)");
  CHECK(patched([&](std::string& b) { put_f64(b, ap + 8, -1); }) ==
        "lens.poly: aperture 0: radius -1 mm is not positive and finite");
  CHECK(patched([&](std::string& b) { put_f64(b, ap + 8, 0); }) ==
        "lens.poly: aperture 0: radius 0 mm is not positive and finite");
  CHECK(patched([&](std::string& b) { put_u32(b, ap + 32, 0); }) ==
        "lens.poly: 12 unexpected bytes after the last aperture");
  // And the untouched blob, resealed, still reads.
  CHECK(patched([](std::string&) {}) == "(no error)");
}

TEST_CASE("blob: random corruption, resealed, never crashes the readers", "[blob]") {
  for (const std::string& good : {write_blob(sample_lens(5)), write_blob(lens_with_ghosts(4))}) {
    std::mt19937 rng(20240601);
    int accepted = 0;
    for (int trial = 0; trial < 4000; ++trial) {
      std::string b = good;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int k = 0; k < edits; ++k) {
        const std::size_t at = 24 + rng() % (b.size() - 32);
        b[at] = static_cast<char>(rng() % 4 == 0 ? 0xff : rng());
      }
      if (rng() % 8 == 0) b.resize(b.size() - 8 - rng() % 64);  // cut the content short
      b = reseal(b.size() >= 32 ? b : good);
      try {
        const CompiledLens lens = read_blob(b, "lens.poly");
        ++accepted;
        CHECK(write_blob(lens) == b);  // whatever is accepted is a consistent lens
      } catch (const Error& e) {
        CHECK(std::string(e.what()).size() > std::string("lens.poly: ").size());
      }
    }
    INFO("accepted " << accepted);
    CHECK(accepted < 4000);
  }
}

TEST_CASE("blob: write_blob refuses a lens it cannot store", "[blob]") {
  CompiledLens lens = tiny_lens();
  auto message = [](const CompiledLens& l) {
    try {
      write_blob(l);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  CompiledLens bad = lens;
  bad.main[2].num_vars = 5;
  CHECK(message(bad) == "blob of t: main dx has 5 variables, the lens 4");
  bad = lens;
  bad.main[0].exponents.pop_back();
  CHECK(message(bad) == "blob of t: main x: 7 exponents for 2 terms of 4 variables");
  bad = lens;
  bad.modulation.coefficients[1] = NAN;
  CHECK(message(bad) == "blob of t: modulation term 1: coefficient nan is not finite");
  bad = lens;
  bad.apertures[0].x.exponents[0] = 3;
  CHECK(message(bad) == "blob of t: aperture 0 x term 0: exponents sum to 3, above the degree 2");
  bad = lens;
  bad.apertures[0].radius = 0;
  CHECK(message(bad) == "blob of t: aperture 0: radius 0 mm is not positive and finite");
  bad = lens;
  bad.degree = 16;
  CHECK(message(bad) == "blob of t: degree 16 is out of range (1 to 15)");
  bad = lens;
  bad.output_dir = 0;
  CHECK(message(bad) == "blob of t: output direction 0 is neither 1 nor -1");
}

TEST_CASE("blob: save_blob and load_blob go through a file", "[blob]") {
  const CompiledLens lens = sample_lens(5);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("polyopt_blob_test_" + std::to_string(std::random_device{}()) + ".poly"))
                               .string();
  save_blob(lens, path);
  require_equal(load_blob(path), lens);
  std::remove(path.c_str());
  try {
    load_blob(path);
    FAIL("no error for a missing file");
  } catch (const Error& e) {
    CHECK(e.where() == path);
  }
}

TEST_CASE("blob: the C header reads the blob and evaluates rays as SparsePoly does", "[blob]") {
  for (int variant = 0; variant < 6; ++variant) {
    const int nv = 4 + variant % 2;
    const bool pupil_angle = variant >= 2, stretched = variant >= 4;
    INFO("num_vars " << nv << (pupil_angle ? ", pupil and angle variables" : "") << (stretched ? ", stretched" : ""));
    CompiledLens lens = sample_lens(nv);
    lens.input.pupil_angle = pupil_angle;
    lens.input.pupil_mm = pupil_angle ? 7.5 : 0;
    lens.input.rim_stretch = stretched ? 0.4 : 0;
    lens.input.rim_mm = stretched ? 5.0 : 0;
    const std::string bytes = write_blob(lens);
    require_equal(read_blob(bytes, "lens.poly"), lens);
    // The flags, and the distance (and the rim radius and stretch) after everything else.
    CHECK((get_u32(bytes, 32) & POLYOPT_BLOB_FLAG_PUPIL_ANGLE) == (pupil_angle ? POLYOPT_BLOB_FLAG_PUPIL_ANGLE : 0u));
    CHECK((get_u32(bytes, 32) & POLYOPT_BLOB_FLAG_RIM_STRETCH) == (stretched ? POLYOPT_BLOB_FLAG_RIM_STRETCH : 0u));
    CHECK(bytes.size() == write_blob(sample_lens(nv)).size() + (pupil_angle ? 8 : 0) + (stretched ? 16 : 0));
    polyopt_blob blob;
    char message[POLYOPT_BLOB_MESSAGE_SIZE];
    REQUIRE(polyopt_blob_read(bytes.data(), bytes.size(), &blob, message, sizeof message) == POLYOPT_BLOB_OK);
    CHECK(std::string(blob.name) == lens.name);
    CHECK(blob.version == 6);
    CHECK(blob.num_ghosts == 0);
    CHECK(blob.ghosts == nullptr);
    CHECK(blob.pupil_angle == (pupil_angle ? 1 : 0));
    if (pupil_angle) CHECK(blob.pupil_mm == 7.5);
    CHECK(blob.rim_stretch == (stretched ? 0.4 : 0.0));
    CHECK(blob.rim_mm == (stretched ? 5.0 : 0.0));
    CHECK(blob.num_vars == nv);
    CHECK(blob.degree == lens.degree);
    CHECK(blob.lambda0_nm == lens.wavelength_nm);
    CHECK(blob.reverse == lens.reverse);
    CHECK(blob.lambert == lens.lambert);
    CHECK(blob.image_distance_mm == lens.image_distance_mm);
    CHECK(blob.output_dir == lens.output_dir);
    REQUIRE(blob.num_apertures == lens.apertures.size());
    CHECK(blob.apertures[0].stop == 1);
    CHECK(blob.apertures[1].surface == 4);
    CHECK(blob.main[0].num_terms == lens.main[0].num_terms());

    std::mt19937 rng(7 + nv);
    std::uniform_real_distribution<double> pos(-6, 6), dir(-0.4, 0.4), lambda(420, 680);
    int passed = 0, blocked = 0;
    for (int i = 0; i < 2000; ++i) {
      double in[5] = {pos(rng), pos(rng), dir(rng), dir(rng), lambda(rng)};
      if (i == 0) in[2] = 0.9, in[3] = 0.5;  // not a ray
      if (i == 1) in[0] = NAN;
      if (i == 2) in[4] = INFINITY;             // blocked with 5 variables, ignored with 4
      if (i == 3) in[2] = 3e-5, in[3] = -2e-5;  // near the axis: asin(s)/s by its series
      double ref[4], ref_t, out[4], t;
      const int expected = reference_trace(lens, in, ref, &ref_t);
      const int got = polyopt_blob_eval(&blob, in, out, &t);
      INFO("ray " << i << ": " << in[0] << " " << in[1] << " " << in[2] << " " << in[3] << " " << in[4]);
      REQUIRE(got == expected);
      if (got) {
        ++passed;
        for (int k = 0; k < 4; ++k) CHECK(out[k] == Approx(ref[k]).epsilon(1e-14).margin(1e-14));
        CHECK(t == Approx(ref_t).epsilon(1e-14));
      } else {
        ++blocked;
        for (int k = 0; k < 4; ++k) CHECK(std::isnan(out[k]));
        CHECK(std::isnan(t));
      }
    }
    CHECK(passed > 200);
    CHECK(blocked > 200);
    polyopt_blob_free(&blob);
    CHECK(blob.storage == nullptr);
  }
}

TEST_CASE("blob: an obscured aperture keeps its obscuration, and the C reader blocks inside it", "[blob]") {
  for (int nv : {4, 5}) {
    INFO("num_vars " << nv);
    CompiledLens lens = sample_lens(nv);
    lens.apertures[0].obscuration = 1.25;  // the stop: a disc of 1.25 of its 4 mm
    const std::string bytes = write_blob(lens);
    require_equal(read_blob(bytes, "lens.poly"), lens);
    CHECK(write_blob(read_blob(bytes, "lens.poly")) == bytes);
    // The obscured flag and one f64 more than the same lens without the disc.
    CHECK(bytes.size() == write_blob(sample_lens(nv)).size() + 8);
    polyopt_blob blob;
    char message[POLYOPT_BLOB_MESSAGE_SIZE];
    REQUIRE(polyopt_blob_read(bytes.data(), bytes.size(), &blob, message, sizeof message) == POLYOPT_BLOB_OK);
    CHECK(blob.apertures[0].obscuration == 1.25);
    CHECK(blob.apertures[1].obscuration == 0);
    // Rays through the stop's disc are blocked, the ring passes: the C reader and the reference
    // rule agree ray for ray, and the disc decides many rays.
    std::mt19937 rng(11 + nv);
    std::uniform_real_distribution<double> pos(-3, 3), dir(-0.2, 0.2), lambda(420, 680);
    int obscured = 0, passed = 0;
    for (int i = 0; i < 3000; ++i) {
      double in[5] = {pos(rng), pos(rng), dir(rng), dir(rng), lambda(rng)};
      double ref[4], ref_t, out[4], t;
      const int expected = reference_trace(lens, in, ref, &ref_t);
      const int got = polyopt_blob_eval(&blob, in, out, &t);
      INFO("ray " << i << ": " << in[0] << " " << in[1] << " " << in[2] << " " << in[3] << " " << in[4]);
      REQUIRE(got == expected);
      CHECK(evaluate_compiled(lens, RayIn{in[0], in[1], in[2], in[3], in[4]}).valid() == (got == 1));
      const double x[5] = {in[0], in[1], in[2], in[3], in[4] - lens.wavelength_nm};
      const double sx = lens.apertures[0].x.evaluate(x), sy = lens.apertures[0].y.evaluate(x);
      if (sx * sx + sy * sy < 1.25 * 1.25) {
        ++obscured;
        CHECK(got == 0);
      }
      passed += got;
    }
    CHECK(obscured > 100);
    CHECK(passed > 300);
    polyopt_blob_free(&blob);
  }
}

TEST_CASE("blob: version 3, the format before obscurations, is still read", "[blob]") {
  const CompiledLens lens = sample_lens(4);
  require_reads_as(as_version(lens, 3), 3, lens);
  // A version-3 blob cannot hold an obscuration: the flag is unknown there.
  CompiledLens obscured = lens;
  obscured.apertures[1].obscuration = 2;
  CHECK(error_of(as_version(obscured, 3)) == "lens.poly: aperture 1: unknown flags 0x2 (stop 0x1)");
}

TEST_CASE("blob: an obscuration outside (0, radius) is refused on writing and on reading", "[blob]") {
  CompiledLens lens = tiny_lens();  // one aperture, the stop, radius 2
  lens.apertures[0].obscuration = 2;
  CHECK_THROWS_WITH(write_blob(lens),
                    "blob of t: aperture 0: obscuration 2 mm is not positive and below the radius 2 mm");
  lens.apertures[0].obscuration = -0.5;
  CHECK_THROWS_WITH(write_blob(lens),
                    "blob of t: aperture 0: obscuration -0.5 mm is not positive and below the radius 2 mm");
  lens.apertures[0].obscuration = NAN;
  CHECK_THROWS_WITH(write_blob(lens),
                    "blob of t: aperture 0: obscuration nan mm is not positive and below the radius 2 mm");
  // On reading: the obscuration's f64 follows the radius; x and y (1 term each) and the checksum end the blob.
  lens.apertures[0].obscuration = 0.5;
  const std::string good = write_blob(lens);
  const std::size_t at = good.size() - 8 - 2 * (4 + 8 + 4) - 8;
  for (double bad : {2.0, 3.0, 0.0, -1.0, double(NAN)}) {
    std::string b = good;
    put_f64(b, at, bad);
    CHECK(error_of(reseal(b)) == fmt::format("lens.poly: aperture 0: obscuration {:g} mm is not positive and below "
                                             "the radius 2 mm",
                                             bad));
  }
}

TEST_CASE("blob: a fitted lens keeps its domain, and the C reader tests rays against it", "[blob]") {
  for (int nv : {4, 5}) {
    INFO("num_vars " << nv);
    CompiledLens lens = sample_lens(nv);
    lens.domain.fitted = true;
    lens.domain.lo = {-6, -5, -0.3, -0.25, -150};
    lens.domain.hi = {6, 5, 0.3, 0.25, 110};
    const std::string bytes = write_blob(lens);
    const CompiledLens back = read_blob(bytes, "lens.poly");
    CHECK(back.domain.fitted);
    for (int v = 0; v < nv; ++v) {
      CHECK(back.domain.lo[v] == lens.domain.lo[v]);
      CHECK(back.domain.hi[v] == lens.domain.hi[v]);
    }
    CHECK(write_blob(back) == bytes);
    // The domain is 2 * nv doubles after the header's fields: the fitted blob is that much longer.
    CompiledLens taylor = lens;
    taylor.domain.fitted = false;
    CHECK(bytes.size() == write_blob(taylor).size() + 16 * static_cast<std::size_t>(nv));
    CHECK(get_u32(bytes, 32) == (nv == 5 ? 7u : 6u));  // (reverse) | lambert | fitted

    polyopt_blob blob;
    REQUIRE(polyopt_blob_read(bytes.data(), bytes.size(), &blob, nullptr, 0) == POLYOPT_BLOB_OK);
    CHECK(blob.fitted == 1);
    for (int v = 0; v < nv; ++v) {
      CHECK(blob.domain_lo[v] == lens.domain.lo[v]);
      CHECK(blob.domain_hi[v] == lens.domain.hi[v]);
    }
    std::mt19937 rng(11 + nv);
    std::uniform_real_distribution<double> pos(-8, 8), dir(-0.4, 0.4), lambda(380, 720);
    int inside = 0, outside = 0;
    for (int i = 0; i < 2000; ++i) {
      double in[5] = {pos(rng), pos(rng), dir(rng), dir(rng), lambda(rng)};
      if (i == 0) in[0] = 6, in[1] = -5, in[2] = 0.3, in[3] = -0.25;  // on the corner: inside
      if (i == 1) in[0] = NAN;                                        // never inside
      const double v[5] = {in[0], in[1], in[2], in[3], in[4] - lens.wavelength_nm};
      const bool expected = lens.domain.contains(v, nv);
      INFO("ray " << i << ": " << in[0] << " " << in[1] << " " << in[2] << " " << in[3] << " " << in[4]);
      if (i == 0) CHECK(expected == (nv == 4 || (v[4] >= -150 && v[4] <= 110)));
      if (i == 1) CHECK_FALSE(expected);
      REQUIRE(polyopt_blob_in_domain(&blob, in) == (expected ? 1 : 0));
      (expected ? inside : outside) += 1;
    }
    CHECK(inside > 200);
    CHECK(outside > 200);
    polyopt_blob_free(&blob);

    // A Taylor blob holds everywhere.
    const std::string taylor_bytes = write_blob(taylor);
    REQUIRE(polyopt_blob_read(taylor_bytes.data(), taylor_bytes.size(), &blob, nullptr, 0) == POLYOPT_BLOB_OK);
    CHECK(blob.fitted == 0);
    const double far[5] = {1e9, -1e9, 0.9, 0.3, 1e4};
    CHECK(polyopt_blob_in_domain(&blob, far) == 1);
    polyopt_blob_free(&blob);
  }
}

TEST_CASE("blob: the C eval blocks an output direction outside the unit circle", "[blob]") {
  CompiledLens lens = tiny_lens();
  lens.main[2] = make_poly(4, {{3.0, {0, 0, 1}}});  // dx' = 3 dx
  lens.apertures.clear();
  const std::string bytes = write_blob(lens);
  polyopt_blob blob;
  REQUIRE(polyopt_blob_read(bytes.data(), bytes.size(), &blob, nullptr, 0) == POLYOPT_BLOB_OK);
  double out[4], t;
  const double inside[5] = {0, 0, 0.3, 0, 0}, outside[5] = {0, 0, 0.34, 0, 0};
  CHECK(polyopt_blob_eval(&blob, inside, out, &t) == 1);
  CHECK(out[2] == Approx(0.9));
  CHECK(polyopt_blob_eval(&blob, outside, out, &t) == 0);
  CHECK(std::isnan(out[2]));
  polyopt_blob_free(&blob);
}

TEST_CASE("blob: the C header's sample_aperture agrees with the library's", "[blob][sampling]") {
  const Lens clear = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/double_gauss_50mm.json");
  // Also with a disc of 40 % of the stop's radius on the stop: the stop points inside it blocked.
  Lens obscured_lens = clear;
  for (Surface& s : obscured_lens.surfaces)
    if (s.stop) s.obscuration = 0.4 * s.semi_diameter;
  // And a fit in the pupil variables stretched toward the rim: the C solver's ray back from them.
  for (int variant = 0; variant < 4; ++variant) {
    const bool reverse = variant == 1, obscured = variant == 2, stretched = variant == 3;
    const Lens& lens = obscured ? obscured_lens : clear;
    int blocked_by_disc = 0;
    CompileOptions o;
    o.degree = 5;
    o.reverse = reverse;
    o.fit = stretched;
    o.fit_rim_stretch = stretched ? 0.4 : 0;
    o.train_rays = 6000;
    const CompiledLens c = compile_lens(lens, o);
    REQUIRE(c.input.stretched() == stretched);
    const ApertureSampler sampler(c);
    const std::string bytes = write_blob(c);
    polyopt_blob blob;
    REQUIRE(polyopt_blob_read(bytes.data(), bytes.size(), &blob, nullptr, 0) == POLYOPT_BLOB_OK);
    int valid = 0;
    for (double sx : {0.0, 9.0, -16.0})
      for (double sy : {0.0, 6.0, -10.5})
        for (double u : {-0.95, -0.3, 0.0, 0.6})
          for (double v : {-0.5, 0.0, 0.7}) {
            if (u * u + v * v > 1) continue;
            for (double scale : {1.0, 0.5}) {
              const double sensor[2] = {sx, sy}, uv[2] = {u, v};
              const ApertureSample s = sampler.sample(sensor, uv, c.wavelength_nm, scale);
              double ray[4], weight;
              int iterations;
              const int status =
                  polyopt_blob_sample_aperture(&blob, sensor, uv, c.wavelength_nm, scale, ray, &weight, &iterations);
              INFO("reverse " << reverse << " obscured " << obscured << " stretched " << stretched << " sensor " << sx
                              << " " << sy << " stop " << u << " " << v << " scale " << scale << ": library "
                              << describe(s.status, s.surface) << ", C status " << status);
              REQUIRE((status == 0) == s.valid);
              if (obscured && std::hypot(u, v) * scale < 0.4) {
                ++blocked_by_disc;
                CHECK(s.status == SampleStatus::rim);
                CHECK(status == 2);
              }
              if (!s.valid) continue;
              ++valid;
              for (int k = 0; k < 4; ++k) CHECK(std::abs(ray[k] - s.ray[k]) < 1e-9 * (1 + std::abs(s.ray[k])));
              CHECK(std::abs(weight / s.weight - 1) < 1e-7);
            }
          }
    CHECK(valid > (obscured ? 40 : 100));
    if (obscured) CHECK(blocked_by_disc > 20);
    const double sensor[2] = {0, 0}, outside[2] = {1, 1};
    double ray[4], weight;
    int iterations;
    CHECK(polyopt_blob_sample_aperture(&blob, sensor, outside, 550, 1, ray, &weight, &iterations) == 3);
    CHECK(std::isnan(ray[0]));
    CHECK(weight == 0);
    polyopt_blob_free(&blob);
  }
}

}  // namespace polyopt

namespace polyopt {
namespace {

TEST_CASE("blob: the ghosts round-trip, and the C reader evaluates each ghost's system", "[blob]") {
  for (int nv : {4, 5}) {
    INFO("num_vars " << nv);
    const CompiledLens lens = lens_with_ghosts(nv);
    const std::string bytes = write_blob(lens);
    CHECK(get_u32(bytes, 8) == 6);
    CHECK((get_u32(bytes, 32) & POLYOPT_BLOB_FLAG_GHOSTS) == POLYOPT_BLOB_FLAG_GHOSTS);
    // Each ghost is framed (j, i, intensity, length: 24 bytes) around a whole blob of its own.
    CHECK(bytes.size() == write_blob(sample_lens(nv)).size() + 4 + 2 * 24 + write_blob(lens.ghosts[0].system).size() +
                              write_blob(lens.ghosts[1].system).size());
    const CompiledLens back = read_blob(bytes, "lens.poly");
    require_equal(back, lens);
    CHECK(write_blob(back) == bytes);

    polyopt_blob blob;
    char message[POLYOPT_BLOB_MESSAGE_SIZE];
    REQUIRE(polyopt_blob_read(bytes.data(), bytes.size(), &blob, message, sizeof message) == POLYOPT_BLOB_OK);
    REQUIRE(blob.num_ghosts == 2);
    std::mt19937 rng(31 + nv);
    std::uniform_real_distribution<double> pos(-6, 6), dir(-0.4, 0.4), lambda(420, 680);
    for (std::uint32_t g = 0; g < 2; ++g) {
      INFO("ghost " << g);
      const CompiledGhost& ghost = lens.ghosts[g];
      CHECK(blob.ghosts[g].surfaces[0] == static_cast<std::uint32_t>(ghost.path.first));
      CHECK(blob.ghosts[g].surfaces[1] == static_cast<std::uint32_t>(ghost.path.second));
      CHECK(blob.ghosts[g].intensity == ghost.intensity);
      const polyopt_blob& system = blob.ghosts[g].system;
      CHECK(std::string(system.name) == ghost.system.name);
      CHECK(system.num_ghosts == 0);
      CHECK(system.num_apertures == 1);
      int passed = 0, differs = 0;
      for (int i = 0; i < 500; ++i) {
        const double in[5] = {pos(rng), pos(rng), dir(rng), dir(rng), lambda(rng)};
        double ref[4], ref_t, out[4], t, main_out[4], main_t;
        const int expected = reference_trace(ghost.system, in, ref, &ref_t);
        REQUIRE(polyopt_blob_eval(&system, in, out, &t) == expected);
        if (!expected) continue;
        ++passed;
        for (int k = 0; k < 4; ++k) CHECK(out[k] == Approx(ref[k]).epsilon(1e-14).margin(1e-14));
        CHECK(t == Approx(ref_t).epsilon(1e-14));
        // Not the lens's own system: the ghost lands elsewhere.
        if (polyopt_blob_eval(&blob, in, main_out, &main_t) && std::abs(main_out[0] - out[0]) > 1e-6) ++differs;
      }
      CHECK(passed > 50);
      CHECK(differs > 25);
    }
    polyopt_blob_free(&blob);
    CHECK(blob.ghosts == nullptr);
    CHECK(blob.num_ghosts == 0);
  }
}

TEST_CASE("blob: version 4, the format before ghosts, is still read; it cannot hold ghosts", "[blob]") {
  const CompiledLens lens = sample_lens(5);
  CHECK(get_u32(write_blob(lens), 8) == 6);
  require_reads_as(as_version(lens, 4), 4, lens);
  // In version 4 the ghost flag is unknown.
  CHECK(error_of(as_version(lens_with_ghosts(5), 4)) ==
        "lens.poly: unknown flags 0x13 (reverse 0x1, lambert 0x2, fitted 0x4, pupil and angle 0x8)");
}

TEST_CASE("blob: version 5, the format before the rim stretch, is still read; bad stretches are refused", "[blob]") {
  CompiledLens lens = sample_lens(4);
  lens.input.pupil_angle = true;
  lens.input.pupil_mm = 7.5;
  require_reads_as(as_version(lens, 5), 5, lens);
  CompiledLens stretched = lens;
  stretched.input.rim_stretch = 0.4;
  stretched.input.rim_mm = 5;
  // In version 5 the rim stretch's flag is unknown.
  CHECK(error_of(as_version(stretched, 5)) ==
        "lens.poly: unknown flags 0x2a (reverse 0x1, lambert 0x2, fitted 0x4, pupil and angle 0x8, ghosts 0x10)");
  // A stretch of 1 or more, or at no radius, or without the pupil variables, is not stored.
  for (auto [b, a, pupil] : {std::tuple{1.0, 5.0, true}, {0.4, 0.0, true}, {0.4, NAN, true}, {0.4, 5.0, false}}) {
    CompiledLens bad = stretched;
    bad.input.rim_stretch = b;
    bad.input.rim_mm = a;
    bad.input.pupil_angle = pupil;
    INFO("stretch " << b << " at " << a << " mm, pupil variables " << pupil);
    CHECK_THROWS_AS(write_blob(bad), Error);
  }
  // The reader refuses them too: the stretch is the blob's last 8 bytes before the checksum.
  std::string bytes = write_blob(stretched);
  put_f64(bytes, bytes.size() - 16, 1.5);
  CHECK(error_of(reseal(bytes)) == "lens.poly: the rim stretch 1.5 is not between 0 and 1");
  bytes = write_blob(stretched);
  put_f64(bytes, bytes.size() - 24, -2);
  CHECK(error_of(reseal(bytes)) == "lens.poly: the rim radius -2 mm is not positive and finite");
  bytes = write_blob(stretched);
  put_u32(bytes, 32, get_u32(bytes, 32) & ~POLYOPT_BLOB_FLAG_PUPIL_ANGLE);
  CHECK(error_of(reseal(bytes)) ==
        "lens.poly: flags 0x22: the rim stretch (0x20) needs the pupil and angle variables (0x8)");
}

TEST_CASE("blob: ghosts that cannot be stored are refused on writing, damaged ones on reading", "[blob]") {
  const CompiledLens good = lens_with_ghosts(4);
  auto refused = [&](auto edit) {
    CompiledLens lens = good;
    edit(lens);
    try {
      write_blob(lens);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  CHECK(refused([](CompiledLens& l) {
          l.ghosts[1].path = {2, 2};
        }) == "blob of Sample 50mm f/2: ghost 1 [2, 2]: surfaces are not j > i >= 0");
  CHECK(refused([](CompiledLens& l) { l.ghosts[0].intensity = NAN; }) ==
        "blob of Sample 50mm f/2: ghost 0 [3, 1]: intensity nan is not finite and >= 0");
  CHECK(refused([](CompiledLens& l) { l.ghosts[0].system.ghosts.push_back(l.ghosts[1]); }) ==
        "blob of Sample 50mm f/2: ghost 0 [3, 1]: has ghosts of its own");
  CHECK(refused([](CompiledLens& l) { l.ghosts[1].system = sample_lens(5); }) ==
        "blob of Sample 50mm f/2: ghost 1 [4, 0]: 5 variables, the lens 4");
  CHECK(refused([](CompiledLens& l) { l.ghosts[1].system.degree = 0; }) ==
        "blob of Sample 50mm f/2, ghost 1 [4, 0]: degree 0 is out of range (1 to 15)");
  CHECK(refused([](CompiledLens&) {}) == "(no error)");

  // On reading: the first ghost's frame follows the ghost count, right after the lens itself.
  const std::string bytes = write_blob(good);
  const std::size_t count = write_blob(sample_lens(4)).size() - 8, frame = count + 4, nested = frame + 24;
  const std::size_t nested_size = write_blob(good.ghosts[0].system).size();
  auto patched = [&](auto edit) {
    std::string b = bytes;
    edit(b);
    return error_of(reseal(b));
  };
  CHECK(
      patched([&](std::string& b) { put_u32(b, count, 1000); }) ==
      fmt::format("lens.poly: ghost count 1000 does not fit in the remaining {} bytes", bytes.size() - 8 - count - 4));
  CHECK(patched([&](std::string& b) { put_u32(b, frame, 1); }) == "lens.poly: ghost 0: surfaces [1, 1] are not j > i");
  CHECK(patched([&](std::string& b) { put_f64(b, frame + 8, -1); }) ==
        "lens.poly: ghost 0: intensity -1 is not finite and >= 0");
  CHECK(patched([&](std::string& b) { put_u32(b, frame + 20, 1); }) ==
        fmt::format("lens.poly: ghost 0: length {} does not fit in the remaining {} bytes",
                    nested_size + (std::uint64_t{1} << 32), bytes.size() - 8 - nested));
  // The nested blob is read as a blob: its own frame and checksum.
  CHECK(patched([&](std::string& b) { b[nested + 100] = static_cast<char>(b[nested + 100] ^ 0x40); }) ==
        "lens.poly: ghost 0 [3, 1]: checksum mismatch (the file is damaged)");
  CHECK(patched([&](std::string& b) { put_u32(b, frame + 16, static_cast<std::uint32_t>(nested_size - 1)); }) ==
        fmt::format("lens.poly: ghost 0 [3, 1]: truncated: expected {} bytes, got {}", nested_size, nested_size - 1));
  // A ghost whose system claims ghosts of its own is refused before it is read (no deeper nesting).
  CHECK(patched([&](std::string& b) { put_u32(b, nested + 32, get_u32(b, nested + 32) | POLYOPT_BLOB_FLAG_GHOSTS); }) ==
        "lens.poly: ghost 0 [3, 1]: has ghosts of its own");
  CHECK(patched([&](std::string& b) { put_u32(b, count, 1); }) ==
        fmt::format("lens.poly: {} unexpected bytes after the last ghost", bytes.size() - 8 - nested - nested_size));
  CHECK(patched([](std::string&) {}) == "(no error)");
}

}  // namespace
}  // namespace polyopt
