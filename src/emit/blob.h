// The coefficient blob (NAME.poly): a CompiledLens as one little-endian binary file that a
// renderer reads with kernels/polyopt_blob.h. The layout is specified in docs/blob-format.md.
#pragma once

#include <string>

#include "compile/compiler.h"

namespace polyopt {

/// The format version write_blob writes and read_blob reads.
constexpr int kBlobFormatVersion = 6;

/// Throws Error(where, ...) unless `lens` can be stored: 4 or 5 variables, degree 1..15, every
/// polynomial with the lens's variable count, a whole number of exponent rows, finite
/// coefficients, exponent sums within the degree, no repeated term, a finite positive lambda0,
/// a finite image distance, output_dir 1 or -1, apertures with a positive finite radius and an
/// obscuration of 0 or in (0, radius), a name without NUL bytes, and ghosts with j > i >= 0, a
/// finite intensity >= 0 and a storable system of the lens's variable count without ghosts.
void check_storable(const CompiledLens& lens, const std::string& where);

/// The blob's bytes. Throws Error (check_storable) when the lens cannot be stored.
/// `paraxial` and `compile_seconds` are not stored.
std::string write_blob(const CompiledLens& lens);

/// Decodes and validates a blob; `where` names it in messages (a file name). Throws
/// Error(where, what) with the texts of docs/blob-format.md; never reads outside `bytes`.
CompiledLens read_blob(const std::string& bytes, const std::string& where);

/// write_blob to `path`, atomically (no half-written file is ever left behind).
void save_blob(const CompiledLens& lens, const std::string& path);

/// read_blob of the file at `path`.
CompiledLens load_blob(const std::string& path);

}  // namespace polyopt
