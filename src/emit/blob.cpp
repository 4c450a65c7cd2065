#include "emit/blob.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <set>

#include "base/atomic_file.h"
#include "base/error.h"

// The reader is the renderers' C header itself, so polyopt and a renderer refuse exactly the
// same files with exactly the same messages. Its functions are static to this file.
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

namespace polyopt {
namespace {

static_assert(kBlobFormatVersion == POLYOPT_BLOB_VERSION, "one format version");
static_assert(std::numeric_limits<double>::is_iec559, "the blob stores IEEE-754 doubles");

const char* const kMainNames[4] = {"main x", "main y", "main dx", "main dy"};

void check_poly(const SparsePoly& poly, const CompiledLens& lens, const std::string& what, const std::string& where) {
  if (poly.num_vars != lens.num_vars)
    throw Error(where, fmt::format("{} has {} variables, the lens {}", what, poly.num_vars, lens.num_vars));
  const std::size_t n = poly.num_terms();
  if (poly.exponents.size() != n * static_cast<std::size_t>(lens.num_vars))
    throw Error(where, fmt::format("{}: {} exponents for {} terms of {} variables", what, poly.exponents.size(), n,
                                   lens.num_vars));
  if (n > std::numeric_limits<std::uint32_t>::max())
    throw Error(where, fmt::format("{}: {} terms are more than a blob can hold", what, n));
  std::set<std::uint64_t> seen;
  for (std::size_t t = 0; t < n; ++t) {
    if (!std::isfinite(poly.coefficients[t]))
      throw Error(where, fmt::format("{} term {}: coefficient {} is not finite", what, t, poly.coefficients[t]));
    int sum = 0;
    std::uint64_t key = 0;
    for (int v = 0; v < lens.num_vars; ++v) {
      sum += poly.term_exponents(t)[v];
      key = (key << 8) | poly.term_exponents(t)[v];
    }
    if (sum > lens.degree)
      throw Error(where,
                  fmt::format("{} term {}: exponents sum to {}, above the degree {}", what, t, sum, lens.degree));
    if (!seen.insert(key).second)
      throw Error(where, fmt::format("{} term {}: repeats the exponents of an earlier term", what, t));
  }
}

// Little-endian encoding into a byte string.
class Writer {
 public:
  void bytes(const void* data, std::size_t n) { out_.append(static_cast<const char*>(data), n); }
  void u8(std::uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) u8(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) u8(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void f64(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    u64(bits);
  }
  void poly(const SparsePoly& p) {
    u32(static_cast<std::uint32_t>(p.num_terms()));
    for (double c : p.coefficients) f64(c);
    bytes(p.exponents.data(), p.exponents.size());
  }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

SparsePoly to_sparse(const polyopt_blob_poly& p, int num_vars) {
  SparsePoly s;
  s.num_vars = num_vars;
  s.coefficients.assign(p.coefficients, p.coefficients + p.num_terms);
  s.exponents.assign(p.exponents, p.exponents + static_cast<std::size_t>(p.num_terms) * num_vars);
  return s;
}

}  // namespace

void check_storable(const CompiledLens& lens, const std::string& where) {
  if (lens.num_vars != 4 && lens.num_vars != 5)
    throw Error(where, fmt::format("variable count {} is not supported (4 or 5)", lens.num_vars));
  if (lens.degree < 1 || lens.degree > POLYOPT_BLOB_MAX_DEGREE)
    throw Error(where, fmt::format("degree {} is out of range (1 to {})", lens.degree, POLYOPT_BLOB_MAX_DEGREE));
  if (!(std::isfinite(lens.wavelength_nm) && lens.wavelength_nm > 0))
    throw Error(where, fmt::format("lambda0 {} nm is not a positive finite wavelength", lens.wavelength_nm));
  if (!std::isfinite(lens.image_distance_mm))
    throw Error(where, fmt::format("image distance {} mm is not finite", lens.image_distance_mm));
  if (lens.output_dir != 1.0 && lens.output_dir != -1.0)
    throw Error(where, fmt::format("output direction {} is neither 1 nor -1", lens.output_dir));
  if (lens.name.find('\0') != std::string::npos) throw Error(where, "the name contains a NUL byte");
  if (lens.name.size() > std::numeric_limits<std::uint32_t>::max() / 2)
    throw Error(where, fmt::format("the name has {} bytes, too many for a blob", lens.name.size()));
  if (lens.domain.fitted)
    for (int v = 0; v < lens.num_vars; ++v)
      if (!(std::isfinite(lens.domain.lo[v]) && std::isfinite(lens.domain.hi[v]) &&
            lens.domain.lo[v] <= lens.domain.hi[v]))
        throw Error(where, fmt::format("domain of variable {}: [{}, {}] is not a finite range", v, lens.domain.lo[v],
                                       lens.domain.hi[v]));
  if (lens.input.pupil_angle && !std::isfinite(lens.input.pupil_mm))
    throw Error(where, fmt::format("the pupil distance {} is not finite", lens.input.pupil_mm));
  if (lens.input.stretched() && !lens.input.pupil_angle)
    throw Error(where, "the rim stretch needs the pupil and angle variables");
  if (lens.input.stretched() &&
      !(lens.input.rim_stretch < 1 && std::isfinite(lens.input.rim_mm) && lens.input.rim_mm > 0))
    throw Error(where, fmt::format("the rim stretch {} at {} mm is not in (0, 1) at a positive radius",
                                   lens.input.rim_stretch, lens.input.rim_mm));
  for (int i = 0; i < 4; ++i) check_poly(lens.main[i], lens, kMainNames[i], where);
  check_poly(lens.modulation, lens, "modulation", where);
  if (lens.apertures.size() > std::numeric_limits<std::uint32_t>::max())
    throw Error(where, fmt::format("{} apertures are more than a blob can hold", lens.apertures.size()));
  for (std::size_t a = 0; a < lens.apertures.size(); ++a) {
    const Aperture& ap = lens.apertures[a];
    if (ap.surface < 0) throw Error(where, fmt::format("aperture {}: surface index {} is negative", a, ap.surface));
    if (!(std::isfinite(ap.radius) && ap.radius > 0))
      throw Error(where, fmt::format("aperture {}: radius {} mm is not positive and finite", a, ap.radius));
    if (!(ap.obscuration == 0 || (std::isfinite(ap.obscuration) && ap.obscuration > 0 && ap.obscuration < ap.radius)))
      throw Error(where, fmt::format("aperture {}: obscuration {} mm is not positive and below the radius {} mm", a,
                                     ap.obscuration, ap.radius));
    check_poly(ap.x, lens, fmt::format("aperture {} x", a), where);
    check_poly(ap.y, lens, fmt::format("aperture {} y", a), where);
  }
  if (lens.ghosts.size() > std::numeric_limits<std::uint32_t>::max())
    throw Error(where, fmt::format("{} ghosts are more than a blob can hold", lens.ghosts.size()));
  for (std::size_t g = 0; g < lens.ghosts.size(); ++g) {
    const CompiledGhost& ghost = lens.ghosts[g];
    const std::string what = fmt::format("ghost {} [{}, {}]", g, ghost.path.first, ghost.path.second);
    if (!(0 <= ghost.path.second && ghost.path.second < ghost.path.first))
      throw Error(where, fmt::format("{}: surfaces are not j > i >= 0", what));
    if (!(std::isfinite(ghost.intensity) && ghost.intensity >= 0))
      throw Error(where, fmt::format("{}: intensity {} is not finite and >= 0", what, ghost.intensity));
    if (!ghost.system.ghosts.empty()) throw Error(where, fmt::format("{}: has ghosts of its own", what));
    if (ghost.system.num_vars != lens.num_vars)
      throw Error(where, fmt::format("{}: {} variables, the lens {}", what, ghost.system.num_vars, lens.num_vars));
    check_storable(ghost.system, where + ", " + what);
  }
}

std::string write_blob(const CompiledLens& lens) {
  check_storable(lens, lens.name.empty() ? std::string("blob") : "blob of " + lens.name);

  Writer w;
  w.bytes("POLYOPT", 8);  // with its terminating NUL: 8 bytes
  w.u32(POLYOPT_BLOB_VERSION);
  w.u32(POLYOPT_BLOB_BYTE_ORDER_MARK);
  w.u64(0);  // the total length, patched below
  w.u32(static_cast<std::uint32_t>(lens.num_vars));
  w.u32(static_cast<std::uint32_t>(lens.degree));
  w.u32((lens.reverse ? POLYOPT_BLOB_FLAG_REVERSE : 0u) | (lens.lambert ? POLYOPT_BLOB_FLAG_LAMBERT : 0u) |
        (lens.domain.fitted ? POLYOPT_BLOB_FLAG_FITTED : 0u) |
        (lens.input.pupil_angle ? POLYOPT_BLOB_FLAG_PUPIL_ANGLE : 0u) |
        (lens.input.stretched() ? POLYOPT_BLOB_FLAG_RIM_STRETCH : 0u) |
        (lens.ghosts.empty() ? 0u : POLYOPT_BLOB_FLAG_GHOSTS));
  w.u32(static_cast<std::uint32_t>(lens.apertures.size()));
  w.f64(lens.wavelength_nm);
  w.f64(lens.image_distance_mm);
  w.f64(lens.output_dir);
  w.u32(static_cast<std::uint32_t>(lens.name.size()));
  w.bytes(lens.name.data(), lens.name.size());
  for (const SparsePoly& p : lens.main) w.poly(p);
  w.poly(lens.modulation);
  for (const Aperture& ap : lens.apertures) {
    w.u32(static_cast<std::uint32_t>(ap.surface));
    w.u32((ap.stop ? POLYOPT_BLOB_APERTURE_FLAG_STOP : 0u) |
          (ap.obscuration > 0 ? POLYOPT_BLOB_APERTURE_FLAG_OBSCURED : 0u));
    w.f64(ap.radius);
    if (ap.obscuration > 0) w.f64(ap.obscuration);
    w.poly(ap.x);
    w.poly(ap.y);
  }
  if (lens.domain.fitted) {
    for (int v = 0; v < lens.num_vars; ++v) w.f64(lens.domain.lo[v]);
    for (int v = 0; v < lens.num_vars; ++v) w.f64(lens.domain.hi[v]);
  }
  if (lens.input.pupil_angle) w.f64(lens.input.pupil_mm);
  if (lens.input.stretched()) {
    w.f64(lens.input.rim_mm);
    w.f64(lens.input.rim_stretch);
  }
  // Each ghost as a whole blob of its own, so that one reader validates both.
  if (!lens.ghosts.empty()) {
    w.u32(static_cast<std::uint32_t>(lens.ghosts.size()));
    for (const CompiledGhost& g : lens.ghosts) {
      const std::string system = write_blob(g.system);
      w.u32(static_cast<std::uint32_t>(g.path.first));
      w.u32(static_cast<std::uint32_t>(g.path.second));
      w.f64(g.intensity);
      w.u64(system.size());
      w.bytes(system.data(), system.size());
    }
  }

  // The length covers the checksum too; the checksum covers everything before it.
  std::string& out = w.str();
  const std::uint64_t length = out.size() + POLYOPT_BLOB_CHECKSUM_SIZE;
  for (int i = 0; i < 8; ++i) out[16 + i] = static_cast<char>(static_cast<std::uint8_t>(length >> (8 * i)));
  w.u64(polyopt_blob_fnv1a64(out.data(), out.size()));
  return std::move(out);
}

namespace {

CompiledLens from_blob(const polyopt_blob& blob) {
  CompiledLens lens;
  lens.name = blob.name;
  lens.num_vars = blob.num_vars;
  lens.degree = blob.degree;
  lens.wavelength_nm = blob.lambda0_nm;
  lens.reverse = blob.reverse != 0;
  lens.lambert = blob.lambert != 0;
  lens.image_distance_mm = blob.image_distance_mm;
  lens.output_dir = blob.output_dir;
  for (int i = 0; i < 4; ++i) lens.main[i] = to_sparse(blob.main[i], blob.num_vars);
  lens.modulation = to_sparse(blob.modulation, blob.num_vars);
  lens.apertures.reserve(blob.num_apertures);
  for (std::uint32_t a = 0; a < blob.num_apertures; ++a) {
    const polyopt_blob_aperture& in = blob.apertures[a];
    Aperture ap;
    ap.surface = static_cast<int>(in.surface);
    ap.stop = in.stop != 0;
    ap.radius = in.radius;
    ap.obscuration = in.obscuration;
    ap.x = to_sparse(in.x, blob.num_vars);
    ap.y = to_sparse(in.y, blob.num_vars);
    lens.apertures.push_back(std::move(ap));
  }
  lens.domain.fitted = blob.fitted != 0;
  if (lens.domain.fitted)
    for (int v = 0; v < blob.num_vars; ++v) {
      lens.domain.lo[v] = blob.domain_lo[v];
      lens.domain.hi[v] = blob.domain_hi[v];
    }
  lens.input.pupil_angle = blob.pupil_angle != 0;
  lens.input.pupil_mm = blob.pupil_mm;
  lens.input.rim_mm = blob.rim_mm;
  lens.input.rim_stretch = blob.rim_stretch;
  lens.symmetric = find_symmetric_form(lens);  // not stored: recovered once on loading
  for (std::uint32_t g = 0; g < blob.num_ghosts; ++g) {
    const polyopt_blob_ghost& in = blob.ghosts[g];
    CompiledGhost ghost;
    ghost.path = {static_cast<int>(in.surfaces[0]), static_cast<int>(in.surfaces[1])};
    ghost.intensity = in.intensity;
    ghost.system = from_blob(in.system);
    lens.ghosts.push_back(std::move(ghost));
  }
  return lens;
}

}  // namespace

CompiledLens read_blob(const std::string& bytes, const std::string& where) {
  polyopt_blob blob;
  char message[POLYOPT_BLOB_MESSAGE_SIZE];
  if (polyopt_blob_read(bytes.data(), bytes.size(), &blob, message, sizeof message) != POLYOPT_BLOB_OK)
    throw Error(where, message);
  const std::unique_ptr<polyopt_blob, void (*)(polyopt_blob*)> release(&blob, polyopt_blob_free);
  return from_blob(blob);
}

void save_blob(const CompiledLens& lens, const std::string& path) { write_file_atomically(path, write_blob(lens)); }

CompiledLens load_blob(const std::string& path) { return read_blob(read_file(path), path); }

}  // namespace polyopt
