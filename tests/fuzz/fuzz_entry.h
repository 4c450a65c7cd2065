// The fuzz targets' entry points, shared by the libFuzzer executables (fuzz_*.cpp) and the
// regression test that replays every input the fuzzers once crashed on (regression_test.cpp).
// Each feeds one input through a library entry point: polyopt::Error is the expected answer to
// bad input; anything else (another exception, a failed round trip, a sanitizer report) is a bug.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string>

#include "base/error.h"
#include "compile/compiler.h"
#include "compile/import/lens_import.h"
#include "compile/prescription.h"
#include "compile/ray_csv.h"
#include "emit/blob.h"

// The renderers' reader, for its checksum (static here, so it cannot clash with the library's).
#define POLYOPT_BLOB_IMPLEMENTATION
#define POLYOPT_BLOB_STATIC
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#endif
#include "polyopt_blob.h"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace polyopt::fuzz {

/// A broken invariant the fuzzers check beyond "no crash" (a blob that does not round-trip).
/// Uncaught in a fuzzer it terminates the process, which libFuzzer reports as a crash.
struct InvariantFailure : std::logic_error {
  using std::logic_error::logic_error;
};

/// parse_lens on the input as text.
inline void prescription_one(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    parse_lens(text, "fuzz.json");
  } catch (const Error&) {
  }
}

/// The lens-file importers (Zemax, Code V, pbrt, as the input's length picks them), then the
/// prescription loader on what they wrote. Inputs over 64 KiB are left alone (real files are a
/// few kilobytes, and the estimates of missing rims cost a paraxial trace per surface).
inline void import_one(const std::uint8_t* data, std::size_t size) {
  if (size > 65536) return;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const LensFormat formats[] = {LensFormat::zemax, LensFormat::codev, LensFormat::pbrt};
  try {
    const ImportedLens imported = import_lens(bytes, "fuzz", formats[size % 3]);
    parse_lens(imported.prescription.dump(), "fuzz");
  } catch (const Error&) {
  }
}

/// RayCsvReader over the input, reading every row.
inline void rays_csv_one(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    RayCsvReader reader(in, "fuzz.csv", 550.0);
    RayIn ray;
    while (reader.next(ray)) {
    }
  } catch (const Error&) {
  }
}

/// parse_lens, then compile_lens at degree 1 to 3 (and spectral, reverse, lambert as the input's
/// length picks them), then a few rays through evaluate_compiled. Inputs with more than
/// kMaxCompileSurfaces surfaces or aspheric terms are left at the parser, so that every input
/// costs milliseconds.
constexpr std::size_t kMaxCompileSurfaces = 16;
constexpr std::size_t kMaxAsphericTerms = 6;
inline void compile_one(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Lens lens;
  try {
    lens = parse_lens(text, "fuzz.json");
  } catch (const Error&) {
    return;
  }
  if (lens.surfaces.size() > kMaxCompileSurfaces) return;
  for (const Surface& s : lens.surfaces)
    if (s.aspheric.size() > kMaxAsphericTerms) return;
  CompileOptions options;
  options.degree = 1 + static_cast<int>(size % 3);
  options.spectral = (size / 3) % 2 == 1;
  options.reverse = (size / 6) % 2 == 1;
  options.lambert = (size / 12) % 2 == 1;
  CompiledLens compiled;
  try {
    compiled = compile_lens(lens, options);
  } catch (const Error&) {
    return;
  }
  const double l0 = compiled.wavelength_nm;
  const RayIn rays[] = {{0, 0, 0, 0, l0}, {1.5, -2.0, 0.05, -0.02, l0 + 20}, {-20, 15, 0.5, 0.4, l0 - 50}};
  for (const RayIn& r : rays) evaluate_compiled(compiled, r);
}

namespace detail {

inline void blob_accepted(const std::string& bytes) {
  CompiledLens lens;
  try {
    lens = read_blob(bytes, "fuzz.poly");
  } catch (const Error&) {
    return;
  }
  // What read_blob accepts, write_blob must store byte for byte as it was; an older blob
  // (version 3 cannot hold obscurations, 4 ghosts) as the same bytes with the current version
  // and their checksum: each version only added flags and the fields behind them.
  std::string expected = bytes;
  if (static_cast<std::uint8_t>(expected[8]) < POLYOPT_BLOB_VERSION) {
    expected[8] = static_cast<char>(POLYOPT_BLOB_VERSION);
    const std::uint64_t sum = polyopt_blob_fnv1a64(expected.data(), expected.size() - 8);
    for (int i = 0; i < 8; ++i)
      expected[expected.size() - 8 + i] = static_cast<char>(static_cast<std::uint8_t>(sum >> (8 * i)));
  }
  if (write_blob(lens) != expected) throw InvariantFailure("write_blob(read_blob(bytes)) differs from bytes");
  // A few rays through the polynomials, as eval does: on axis, off axis, steep, spectral.
  const RayIn rays[] = {{0, 0, 0, 0, lens.wavelength_nm},
                        {1.5, -2.0, 0.05, -0.02, 486.1},
                        {-20, 15, 0.5, 0.4, 656.3},
                        {1e3, -1e3, 0.9, 0.0, 400}};
  for (const RayIn& r : rays) evaluate_compiled(lens, r);
}

}  // namespace detail

/// read_blob on the input as it is, then with its length field and checksum made consistent so
/// that mutations reach the decoder behind the frame; every accepted blob must round-trip
/// through write_blob and evaluate.
inline void blob_one(const std::uint8_t* data, std::size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  detail::blob_accepted(bytes);
  if (size < 32) return;
  // Offsets of docs/blob-format.md: total length at 16, FNV-1a 64 in the last 8 bytes.
  const std::uint64_t length = size;
  for (int i = 0; i < 8; ++i) bytes[16 + i] = static_cast<char>(static_cast<std::uint8_t>(length >> (8 * i)));
  const std::uint64_t sum = polyopt_blob_fnv1a64(bytes.data(), size - 8);
  for (int i = 0; i < 8; ++i) bytes[size - 8 + i] = static_cast<char>(static_cast<std::uint8_t>(sum >> (8 * i)));
  if (bytes != std::string(reinterpret_cast<const char*>(data), size)) detail::blob_accepted(bytes);
}

}  // namespace polyopt::fuzz
