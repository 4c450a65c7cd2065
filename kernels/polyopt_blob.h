/* polyopt_blob.h: reads a polyopt coefficient blob (NAME.poly) from memory and evaluates it.
 *
 * A self-contained C99 header (it also compiles as C++), stb-style: the declarations are always
 * visible; the implementation is compiled in exactly one translation unit that defines
 * POLYOPT_BLOB_IMPLEMENTATION before including it. Define POLYOPT_BLOB_STATIC as well to make
 * every function static to that unit. The byte layout is specified in docs/blob-format.md.
 *
 *   #define POLYOPT_BLOB_IMPLEMENTATION
 *   #include "polyopt_blob.h"
 *
 *   polyopt_blob lens;
 *   char message[POLYOPT_BLOB_MESSAGE_SIZE];
 *   if (polyopt_blob_read(bytes, size, &lens, message, sizeof message) != POLYOPT_BLOB_OK) {
 *     fprintf(stderr, "lens.poly: %s\n", message);
 *     return 1;
 *   }
 *   double in[5] = {x, y, dx, dy, lambda_nm}, out[4], transmittance;
 *   int passes = polyopt_blob_eval(&lens, in, out, &transmittance);
 *   polyopt_blob_free(&lens);
 *
 * A blob compiled with its ghosts (polyopt compile --ghosts) carries each two-reflection ghost as
 * a system of its own, evaluated the same way: polyopt_blob_eval(&lens.ghosts[g].system, ...).
 *
 * Reading never aborts and never reads outside [data, data + size): every failure returns a
 * status code and writes a one-line message. The reader decodes little-endian bytes itself, so
 * it works on hosts of either byte order; it assumes IEEE-754 doubles.
 */
#ifndef POLYOPT_BLOB_H
#define POLYOPT_BLOB_H

#include <stddef.h>
#include <stdint.h>

#ifdef POLYOPT_BLOB_STATIC
#if defined(__GNUC__)
/* A user of a few of the functions is not warned about the others. */
#define POLYOPT_BLOB_DEF static __attribute__((unused))
#else
#define POLYOPT_BLOB_DEF static
#endif
#else
#define POLYOPT_BLOB_DEF extern
#endif

#define POLYOPT_BLOB_VERSION 6u
#define POLYOPT_BLOB_OLDEST_VERSION 3u /* versions 3 to 5 lack later fields and flags: still read */
#define POLYOPT_BLOB_BYTE_ORDER_MARK 0x01020304u
#define POLYOPT_BLOB_HEADER_SIZE 68u  /* fixed header, before the name */
#define POLYOPT_BLOB_CHECKSUM_SIZE 8u /* FNV-1a 64 at the end */
#define POLYOPT_BLOB_MAX_DEGREE 15
#define POLYOPT_BLOB_FLAG_REVERSE 0x1u
#define POLYOPT_BLOB_FLAG_LAMBERT 0x2u
#define POLYOPT_BLOB_FLAG_FITTED 0x4u      /* fitted polynomials: the domain follows the apertures */
#define POLYOPT_BLOB_FLAG_PUPIL_ANGLE 0x8u /* polynomials of the pupil and angle variables: z follows */
#define POLYOPT_BLOB_FLAG_GHOSTS 0x10u     /* version 5: the ghost systems follow everything else */
#define POLYOPT_BLOB_FLAG_RIM_STRETCH 0x20u /* version 6: the pupil variable's stretch follows z */
#define POLYOPT_BLOB_APERTURE_FLAG_STOP 0x1u
#define POLYOPT_BLOB_APERTURE_FLAG_OBSCURED 0x2u /* version 4: the obscuration's radius follows the radius */
#define POLYOPT_BLOB_MESSAGE_SIZE 256            /* enough for every message */

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes of polyopt_blob_read. */
enum polyopt_blob_status {
  POLYOPT_BLOB_OK = 0,
  POLYOPT_BLOB_BAD_MAGIC = 1,      /* not a polyopt blob */
  POLYOPT_BLOB_BAD_VERSION = 2,    /* a format version this reader does not know */
  POLYOPT_BLOB_BAD_BYTE_ORDER = 3, /* byte-order mark other than little-endian */
  POLYOPT_BLOB_TRUNCATED = 4,      /* fewer bytes than the header announces */
  POLYOPT_BLOB_BAD_LENGTH = 5,     /* more bytes than announced, or an impossible length */
  POLYOPT_BLOB_BAD_CHECKSUM = 6,   /* the file is damaged */
  POLYOPT_BLOB_BAD_CONTENT = 7,    /* a count or value out of range */
  POLYOPT_BLOB_OUT_OF_MEMORY = 8
};

/* One polynomial: num_terms coefficients, and num_vars exponents per term, term after term. */
typedef struct polyopt_blob_poly {
  uint32_t num_terms;
  const double* coefficients;
  const uint8_t* exponents;
} polyopt_blob_poly;

/* One aperture test: the ray's position (x, y) on a surface must satisfy x^2 + y^2 <= radius^2
 * and, where the surface has a central obscuration (obscuration > 0), x^2 + y^2 >= obscuration^2. */
typedef struct polyopt_blob_aperture {
  uint32_t surface; /* index in the prescription (in traced order) */
  int stop;         /* 1: the aperture stop, 0: a rim */
  double radius;    /* mm, > 0 */
  polyopt_blob_poly x, y;
  double obscuration; /* mm, radius of the central opaque disc, 0 <= obscuration < radius; 0 = none */
} polyopt_blob_aperture;

struct polyopt_blob_ghost;

typedef struct polyopt_blob {
  uint32_t version;
  int num_vars;              /* 4: (x, y, dx, dy); 5: (x, y, dx, dy, lambda - lambda0) */
  int degree;                /* 1..15: no term's exponents sum above it */
  int reverse, lambert;      /* flags: traced image -> object; Lambertian cosine in the modulation */
  double lambda0_nm;         /* the fifth variable is lambda_nm - lambda0_nm */
  double image_distance_mm;  /* last vertex to the image plane */
  double output_dir;         /* sign of dz at the output plane: 1 or -1 */
  const char* name;          /* NUL-terminated */
  polyopt_blob_poly main[4]; /* x, y, dx, dy at the output plane */
  polyopt_blob_poly modulation;
  uint32_t num_apertures;
  const polyopt_blob_aperture* apertures;
  /* A fitted blob (fitted = 1) holds only over the box of inputs it was fitted on:
   * domain_lo[v] <= x[v] <= domain_hi[v] for its num_vars variables (x, y, dx, dy[, lambda -
   * lambda0]). polyopt_blob_eval still evaluates rays outside it; polyopt_blob_in_domain tells. */
  int fitted;
  double domain_lo[5], domain_hi[5];
  /* pupil_angle = 1: the polynomials (and the domain) are functions not of the ray (x, y, dx, dy)
   * but of x~ = x + z dx/dz, y~ = y + z dy/dz, (dx~, dy~) = (dx, dy) asin(s)/s with s = |(dx, dy)|
   * and z = pupil_mm (docs/fitting.md); polyopt_blob_eval and polyopt_blob_in_domain change to
   * them themselves. */
  int pupil_angle;
  double pupil_mm;
  /* rim_stretch > 0 (version 6, only with pupil_angle): (x~, y~) is then stretched toward the rim
   * of its domain, radius a = rim_mm: scaled by k = sqrt(2 / (1 + b + sqrt(max((1 + b)^2 - 4 b q,
   * 0)))), q = |(x~, y~)|^2 / a^2, b = rim_stretch (docs/fitting.md); 0 for none. */
  double rim_stretch, rim_mm;
  /* The ghosts (lens flare, version 5): num_ghosts two-reflection paths, each with its own system;
   * 0 and NULL for a blob compiled without them. */
  uint32_t num_ghosts;
  const struct polyopt_blob_ghost* ghosts;
  void* storage; /* the one allocation behind the arrays of this system; see polyopt_blob_free */
} polyopt_blob;

/* One ghost: the light that reflects at surface surfaces[0] (j), then at surfaces[1] (i < j), and
 * reaches the image; `system` maps the same input ray as the blob's own to where the ghost lands
 * (its modulation carries the two reflectances). `intensity` is its transmittance on the axis ray,
 * against the direct image's ~1: a renderer may skip the faint ones. A ghost's system has the
 * blob's variable count and no ghosts of its own. */
typedef struct polyopt_blob_ghost {
  uint32_t surfaces[2];
  double intensity;
  polyopt_blob system;
} polyopt_blob_ghost;

/* Validates and decodes `size` bytes at `data` into `blob`. On failure returns a status other
 * than POLYOPT_BLOB_OK, leaves `blob` empty (safe to free) and writes a message (at most
 * message_size bytes, NUL included; `message` may be NULL). */
POLYOPT_BLOB_DEF int polyopt_blob_read(const void* data, size_t size, polyopt_blob* blob, char* message,
                                       size_t message_size);

/* Releases what polyopt_blob_read allocated; the blob is left empty. */
POLYOPT_BLOB_DEF void polyopt_blob_free(polyopt_blob* blob);

/* FNV-1a 64 of `size` bytes (the blob's checksum). */
POLYOPT_BLOB_DEF uint64_t polyopt_blob_fnv1a64(const void* data, size_t size);

/* The polynomial at x[0 .. num_vars): the sum over terms of coefficient * prod x[v]^e[v]. */
POLYOPT_BLOB_DEF double polyopt_blob_poly_eval(const polyopt_blob_poly* poly, int num_vars, const double* x);

/* 1 when the ray (x, y, dx, dy, lambda_nm) lies in the domain the blob was fitted on (always for
 * Taylor blobs), 0 otherwise. */
POLYOPT_BLOB_DEF int polyopt_blob_in_domain(const polyopt_blob* blob, const double in[5]);

/* Traces one ray (x, y, dx, dy, lambda_nm) with the blob's polynomials, as the generated OpenCL C
 * does: the ray is blocked when it is invalid (dx^2 + dy^2 >= 1 or a non-finite component), when
 * an aperture test fails, or when a result is not finite or the output direction has
 * dx^2 + dy^2 >= 1. Returns 1 when the ray passes (out[] =
 * x, y, dx, dy on the output plane, *transmittance = the modulation), 0 when it is blocked (out[]
 * and *transmittance are NaN). lambda_nm is ignored by 4-variable blobs. */
POLYOPT_BLOB_DEF int polyopt_blob_eval(const polyopt_blob* blob, const double in[5], double out[4],
                                       double* transmittance);

/* The polynomial at x[0 .. num_vars) and its derivatives by x, y, dx, dy (grad[0..4)). */
POLYOPT_BLOB_DEF double polyopt_blob_poly_eval_gradient(const polyopt_blob_poly* poly, int num_vars, const double* x,
                                                        double grad[4]);

/* Aperture sampling (polyopt docs/sampling.md): the ray that leaves the sensor point sensor[]
 * (mm) and crosses the stop at stop[] (a point of the unit disc, a fraction of the stop radius
 * times stop_scale, in (0, 1]), by damped Newton on the polynomials and their derivatives (4 x 4
 * for a forward blob, 2 x 2 in the directions for a reverse one), from the paraxial guess.
 * ray[] is in polyopt_blob_eval's input convention (forward: the object-side ray; reverse: the
 * sensor ray); *weight = pi T |det d(dx, dy at the sensor)/d(u, v)|, so that uniform stop points
 * estimate the sensor irradiance. Returns 0 when a ray was found that passes (ray, weight,
 * iterations set), 1 when Newton does not converge, 2 when the ray found is blocked by an
 * aperture, 3 on bad input or a blob without an aperture stop; then ray[] is NaN, weight 0. */
POLYOPT_BLOB_DEF int polyopt_blob_sample_aperture(const polyopt_blob* blob, const double sensor[2],
                                                  const double stop[2], double lambda_nm, double stop_scale,
                                                  double ray[4], double* weight, int* iterations);

#ifdef __cplusplus
}
#endif

#endif /* POLYOPT_BLOB_H */

/* ------------------------------------------------------------------------------------------ */

#ifdef POLYOPT_BLOB_IMPLEMENTATION
#ifndef POLYOPT_BLOB_IMPLEMENTATION_DONE
#define POLYOPT_BLOB_IMPLEMENTATION_DONE

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Decoding state: bytes [pos, end) are still to be read; `fill` = 0 validates and counts,
 * `fill` = 1 stores into the storage (second pass, over bytes already validated). */
typedef struct polyopt_blob__reader {
  const unsigned char* bytes;
  size_t pos, end;
  int num_vars, degree;
  int fitted;      /* the domain follows the apertures */
  int pupil_angle; /* the pupil distance follows the domain */
  int rim_stretch; /* the rim radius and the stretch follow the pupil distance */
  uint32_t version;
  int ghosts;               /* the ghost section follows the pupil distance */
  uint32_t num_ghosts;      /* counted by the first pass */
  polyopt_blob_ghost* ghost_array; /* filled by the second pass */
  int fill;
  char* message;
  size_t message_size;
  unsigned char* seen; /* bitmap of exponent keys, for repeated terms (first pass) */
  size_t total_terms;  /* counted by the first pass */
  double* next_coefficient;
  uint8_t* next_exponent;
} polyopt_blob__reader;

static int polyopt_blob__fail(polyopt_blob__reader* r, int status, const char* format, ...) {
  va_list args;
  if (r->message && r->message_size > 0) {
    va_start(args, format);
    vsnprintf(r->message, r->message_size, format, args);
    va_end(args);
  }
  return status;
}

static uint32_t polyopt_blob__u32(const unsigned char* p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint64_t polyopt_blob__u64(const unsigned char* p) {
  return (uint64_t)polyopt_blob__u32(p) | ((uint64_t)polyopt_blob__u32(p + 4) << 32);
}

static double polyopt_blob__f64(const unsigned char* p) {
  uint64_t bits = polyopt_blob__u64(p);
  double value;
  memcpy(&value, &bits, sizeof value);
  return value;
}

POLYOPT_BLOB_DEF uint64_t polyopt_blob_fnv1a64(const void* data, size_t size) {
  const unsigned char* p = (const unsigned char*)data;
  uint64_t hash = 0xcbf29ce484222325ull;
  size_t i;
  for (i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= 0x100000001b3ull;
  }
  return hash;
}

/* Reads a uint32 of the content; `what` names it in the message when the content ends first. */
static int polyopt_blob__read_u32(polyopt_blob__reader* r, const char* what, uint32_t* value) {
  if (r->end - r->pos < 4)
    return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "the content ends inside %s (at byte %lu)", what,
                              (unsigned long)r->pos);
  *value = polyopt_blob__u32(r->bytes + r->pos);
  r->pos += 4;
  return POLYOPT_BLOB_OK;
}

static int polyopt_blob__read_f64(polyopt_blob__reader* r, const char* what, double* value) {
  if (r->end - r->pos < 8)
    return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "the content ends inside %s (at byte %lu)", what,
                              (unsigned long)r->pos);
  *value = polyopt_blob__f64(r->bytes + r->pos);
  r->pos += 8;
  return POLYOPT_BLOB_OK;
}

/* One polynomial: uint32 term count, the coefficients (doubles), the exponents (uint8). */
static int polyopt_blob__read_poly(polyopt_blob__reader* r, const char* what, polyopt_blob_poly* poly) {
  uint32_t n = 0, t;
  size_t remaining, nv = (size_t)r->num_vars;
  const unsigned char* coefficients;
  const unsigned char* exponents;
  int status = polyopt_blob__read_u32(r, what, &n);
  if (status != POLYOPT_BLOB_OK) return status;
  remaining = r->end - r->pos;
  if (n > remaining / (8 + nv))
    return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s: term count %lu does not fit in the remaining %lu bytes",
                              what, (unsigned long)n, (unsigned long)remaining);
  coefficients = r->bytes + r->pos;
  exponents = coefficients + (size_t)n * 8;
  r->pos += (size_t)n * (8 + nv);

  if (!r->fill) {
    /* Validate each term: finite coefficient, exponents within the degree, no term repeated. */
    for (t = 0; t < n; ++t) {
      const unsigned char* e = exponents + (size_t)t * nv;
      double c = polyopt_blob__f64(coefficients + (size_t)t * 8);
      unsigned sum = 0;
      uint32_t key = 0;
      size_t v;
      if (!isfinite(c))
        return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s term %lu: coefficient %g is not finite", what,
                                  (unsigned long)t, c);
      for (v = 0; v < nv; ++v) {
        sum += e[v];
        key = (key << 4) | (e[v] & 15u);
      }
      if (sum > (unsigned)r->degree)
        return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s term %lu: exponents sum to %u, above the degree %d",
                                  what, (unsigned long)t, sum, r->degree);
      if (r->seen[key >> 3] & (1u << (key & 7u)))
        return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s term %lu: repeats the exponents of an earlier term",
                                  what, (unsigned long)t);
      r->seen[key >> 3] = (unsigned char)(r->seen[key >> 3] | (1u << (key & 7u)));
    }
    /* Clear the marks for the next polynomial. Every exponent is <= 15 here (their sum is
     * <= the degree), so the 4-bit keys are exact. A failed read frees the bitmap instead. */
    for (t = 0; t < n; ++t) {
      const unsigned char* e = exponents + (size_t)t * nv;
      uint32_t key = 0;
      size_t v;
      for (v = 0; v < nv; ++v) key = (key << 4) | e[v];
      r->seen[key >> 3] = 0;
    }
    r->total_terms += n;
    return POLYOPT_BLOB_OK;
  }

  poly->num_terms = n;
  poly->coefficients = r->next_coefficient;
  poly->exponents = r->next_exponent;
  for (t = 0; t < n; ++t) r->next_coefficient[t] = polyopt_blob__f64(coefficients + (size_t)t * 8);
  if (n > 0) memcpy(r->next_exponent, exponents, (size_t)n * nv);
  r->next_coefficient += n;
  r->next_exponent += (size_t)n * nv;
  return POLYOPT_BLOB_OK;
}

/* The ghost section: a u32 count, then per ghost u32 j, u32 i, f64 intensity, u64 length and a
 * whole blob of that many bytes, its system (read, and validated, as a blob of its own). */
static int polyopt_blob__read_ghosts(polyopt_blob__reader* r) {
  uint32_t count = 0, g;
  int status = polyopt_blob__read_u32(r, "the ghost count", &count);
  if (status != POLYOPT_BLOB_OK) return status;
  /* A ghost takes at least 24 bytes before its blob, and a blob at least 76. */
  if (count > (r->end - r->pos) / 100)
    return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "ghost count %lu does not fit in the remaining %lu bytes",
                              (unsigned long)count, (unsigned long)(r->end - r->pos));
  for (g = 0; g < count; ++g) {
    char what[32], nested_message[POLYOPT_BLOB_MESSAGE_SIZE];
    uint32_t j = 0, i = 0, low = 0, high = 0;
    double intensity = 0;
    polyopt_blob scratch;
    polyopt_blob* system = r->fill ? &r->ghost_array[g].system : &scratch;
    size_t length;
    snprintf(what, sizeof what, "ghost %lu", (unsigned long)g);
    if ((status = polyopt_blob__read_u32(r, what, &j)) != POLYOPT_BLOB_OK) return status;
    if ((status = polyopt_blob__read_u32(r, what, &i)) != POLYOPT_BLOB_OK) return status;
    if ((status = polyopt_blob__read_f64(r, what, &intensity)) != POLYOPT_BLOB_OK) return status;
    if ((status = polyopt_blob__read_u32(r, what, &low)) != POLYOPT_BLOB_OK) return status;
    if ((status = polyopt_blob__read_u32(r, what, &high)) != POLYOPT_BLOB_OK) return status;
    if (!(i < j && j <= 0x7fffffffu))
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s: surfaces [%lu, %lu] are not j > i", what,
                                (unsigned long)j, (unsigned long)i);
    if (!(isfinite(intensity) && intensity >= 0))
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s: intensity %g is not finite and >= 0", what,
                                intensity);
    if (high != 0 || low > r->end - r->pos)
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s: length %llu does not fit in the remaining %lu bytes",
                                what, (unsigned long long)(((uint64_t)high << 32) | low),
                                (unsigned long)(r->end - r->pos));
    length = low;
    /* Refused before it is read, so that no blob nests reads deeper than one ghost. */
    if (length >= 36 && (polyopt_blob__u32(r->bytes + r->pos + 32) & POLYOPT_BLOB_FLAG_GHOSTS) != 0)
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s [%lu, %lu]: has ghosts of its own", what,
                                (unsigned long)j, (unsigned long)i);
    status = polyopt_blob_read(r->bytes + r->pos, length, system, nested_message, sizeof nested_message);
    if (status != POLYOPT_BLOB_OK)
      return polyopt_blob__fail(r, status, "%s [%lu, %lu]: %s", what, (unsigned long)j, (unsigned long)i,
                                nested_message);
    if (system->num_vars != r->num_vars) {
      const int nested_vars = system->num_vars;
      polyopt_blob_free(system);
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s [%lu, %lu]: %d variables, the blob %d", what,
                                (unsigned long)j, (unsigned long)i, nested_vars, r->num_vars);
    }
    if (system->num_ghosts != 0) {
      polyopt_blob_free(system);
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s [%lu, %lu]: has ghosts of its own", what,
                                (unsigned long)j, (unsigned long)i);
    }
    if (r->fill) {
      r->ghost_array[g].surfaces[0] = j;
      r->ghost_array[g].surfaces[1] = i;
      r->ghost_array[g].intensity = intensity;
    } else {
      polyopt_blob_free(system);
    }
    r->pos += length;
  }
  r->num_ghosts = count;
  return POLYOPT_BLOB_OK;
}

/* The content after the fixed header: the name, the systems, the apertures. Run twice. */
static int polyopt_blob__read_content(polyopt_blob__reader* r, polyopt_blob* blob, uint32_t num_apertures,
                                      polyopt_blob_aperture* apertures, char* name) {
  static const char* const main_names[4] = {"main x", "main y", "main dx", "main dy"};
  uint32_t name_length = 0, a;
  int i, status;
  status = polyopt_blob__read_u32(r, "the name length", &name_length);
  if (status != POLYOPT_BLOB_OK) return status;
  if (name_length > r->end - r->pos)
    return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "name length %lu does not fit in the remaining %lu bytes",
                              (unsigned long)name_length, (unsigned long)(r->end - r->pos));
  if (!r->fill && name_length > 0 && memchr(r->bytes + r->pos, 0, name_length))
    return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "the name contains a NUL byte");
  if (r->fill) {
    if (name_length > 0) memcpy(name, r->bytes + r->pos, name_length);
    name[name_length] = '\0';
    blob->name = name;
  }
  r->pos += name_length;

  for (i = 0; i < 4; ++i) {
    status = polyopt_blob__read_poly(r, main_names[i], &blob->main[i]);
    if (status != POLYOPT_BLOB_OK) return status;
  }
  status = polyopt_blob__read_poly(r, "modulation", &blob->modulation);
  if (status != POLYOPT_BLOB_OK) return status;

  for (a = 0; a < num_apertures; ++a) {
    char what[48];
    uint32_t surface = 0, flags = 0, known_flags;
    double radius = 0, obscuration = 0;
    polyopt_blob_aperture scratch;
    polyopt_blob_aperture* ap = r->fill ? &apertures[a] : &scratch;
    snprintf(what, sizeof what, "aperture %lu", (unsigned long)a);
    if ((status = polyopt_blob__read_u32(r, what, &surface)) != POLYOPT_BLOB_OK) return status;
    if ((status = polyopt_blob__read_u32(r, what, &flags)) != POLYOPT_BLOB_OK) return status;
    if ((status = polyopt_blob__read_f64(r, what, &radius)) != POLYOPT_BLOB_OK) return status;
    if (surface > 0x7fffffffu)
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s: surface index %lu is out of range", what,
                                (unsigned long)surface);
    known_flags = POLYOPT_BLOB_APERTURE_FLAG_STOP | (r->version >= 4u ? POLYOPT_BLOB_APERTURE_FLAG_OBSCURED : 0u);
    if ((flags & ~known_flags) != 0)
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s: unknown flags 0x%lx (%s)", what, (unsigned long)flags,
                                r->version >= 4u ? "stop 0x1, obscured 0x2" : "stop 0x1");
    if (!(isfinite(radius) && radius > 0))
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%s: radius %g mm is not positive and finite", what,
                                radius);
    if (flags & POLYOPT_BLOB_APERTURE_FLAG_OBSCURED) {
      if ((status = polyopt_blob__read_f64(r, what, &obscuration)) != POLYOPT_BLOB_OK) return status;
      if (!(isfinite(obscuration) && obscuration > 0 && obscuration < radius))
        return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT,
                                  "%s: obscuration %g mm is not positive and below the radius %g mm", what, obscuration,
                                  radius);
    }
    ap->surface = surface;
    ap->stop = (flags & POLYOPT_BLOB_APERTURE_FLAG_STOP) != 0;
    ap->radius = radius;
    ap->obscuration = obscuration;
    snprintf(what, sizeof what, "aperture %lu x", (unsigned long)a);
    if ((status = polyopt_blob__read_poly(r, what, &ap->x)) != POLYOPT_BLOB_OK) return status;
    snprintf(what, sizeof what, "aperture %lu y", (unsigned long)a);
    if ((status = polyopt_blob__read_poly(r, what, &ap->y)) != POLYOPT_BLOB_OK) return status;
  }
  if (r->fitted) {
    int v;
    double lo[5], hi[5];
    for (v = 0; v < r->num_vars; ++v)
      if ((status = polyopt_blob__read_f64(r, "the domain", &lo[v])) != POLYOPT_BLOB_OK) return status;
    for (v = 0; v < r->num_vars; ++v)
      if ((status = polyopt_blob__read_f64(r, "the domain", &hi[v])) != POLYOPT_BLOB_OK) return status;
    for (v = 0; v < r->num_vars; ++v) {
      if (!(isfinite(lo[v]) && isfinite(hi[v]) && lo[v] <= hi[v]))
        return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "domain of variable %d: [%g, %g] is not a finite range",
                                  v, lo[v], hi[v]);
      blob->domain_lo[v] = lo[v];
      blob->domain_hi[v] = hi[v];
    }
    blob->fitted = 1;
  }
  if (r->pupil_angle) {
    double z = 0;
    if ((status = polyopt_blob__read_f64(r, "the pupil distance", &z)) != POLYOPT_BLOB_OK) return status;
    if (!isfinite(z)) return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "the pupil distance %g is not finite", z);
    blob->pupil_angle = 1;
    blob->pupil_mm = z;
  }
  if (r->rim_stretch) {
    double rim = 0, stretch = 0;
    if ((status = polyopt_blob__read_f64(r, "the rim radius", &rim)) != POLYOPT_BLOB_OK) return status;
    if ((status = polyopt_blob__read_f64(r, "the rim stretch", &stretch)) != POLYOPT_BLOB_OK) return status;
    if (!(isfinite(rim) && rim > 0))
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "the rim radius %g mm is not positive and finite", rim);
    if (!(stretch > 0 && stretch < 1))
      return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "the rim stretch %g is not between 0 and 1", stretch);
    blob->rim_mm = rim;
    blob->rim_stretch = stretch;
  }
  if (r->ghosts && (status = polyopt_blob__read_ghosts(r)) != POLYOPT_BLOB_OK) return status;
  if (r->pos != r->end)
    return polyopt_blob__fail(r, POLYOPT_BLOB_BAD_CONTENT, "%lu unexpected bytes after the last %s",
                              (unsigned long)(r->end - r->pos), r->ghosts ? "ghost" : "aperture");
  return POLYOPT_BLOB_OK;
}

POLYOPT_BLOB_DEF void polyopt_blob_free(polyopt_blob* blob) {
  uint32_t g;
  if (!blob) return;
  if (blob->ghosts) {
    polyopt_blob_ghost* ghosts = (polyopt_blob_ghost*)blob->ghosts; /* ours to free */
    for (g = 0; g < blob->num_ghosts; ++g) polyopt_blob_free(&ghosts[g].system);
    free(ghosts);
  }
  free(blob->storage);
  memset(blob, 0, sizeof *blob);
}

POLYOPT_BLOB_DEF int polyopt_blob_read(const void* data, size_t size, polyopt_blob* blob, char* message,
                                       size_t message_size) {
  static const unsigned char magic[8] = {'P', 'O', 'L', 'Y', 'O', 'P', 'T', 0};
  const unsigned char* p = (const unsigned char*)data;
  polyopt_blob__reader r;
  uint32_t version, mark, num_vars, degree, flags, num_apertures;
  uint64_t length, stored_sum;
  double lambda0, image_distance, output_dir;
  size_t aperture_bytes, coefficient_offset, exponent_offset, name_offset, total;
  unsigned char* storage;
  int status;

  memset(&r, 0, sizeof r);
  r.bytes = p;
  r.message = message;
  r.message_size = message_size;
  if (message && message_size > 0) message[0] = '\0';
  if (!blob) return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CONTENT, "no blob to read into");
  memset(blob, 0, sizeof *blob);
  if (!p && size > 0) return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CONTENT, "no data");

  /* The frame: magic, version, byte order, length, checksum, in that order. */
  if (memcmp(p ? (const void*)p : (const void*)magic, magic, size < 8 ? size : 8) != 0)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_MAGIC, "not a polyopt blob (bad magic)");
  if (size < 24)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_TRUNCATED, "truncated: expected at least 24 bytes, got %lu",
                              (unsigned long)size);
  version = polyopt_blob__u32(p + 8);
  if (version < POLYOPT_BLOB_OLDEST_VERSION || version > POLYOPT_BLOB_VERSION)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_VERSION,
                              "blob format version %lu is not supported (this polyopt reads versions %u to %u)",
                              (unsigned long)version, POLYOPT_BLOB_OLDEST_VERSION, POLYOPT_BLOB_VERSION);
  r.version = version;
  mark = polyopt_blob__u32(p + 12);
  if (mark != POLYOPT_BLOB_BYTE_ORDER_MARK)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_BYTE_ORDER,
                              "unsupported byte order (mark 0x%08lx; this polyopt reads little-endian blobs)",
                              (unsigned long)mark);
  length = polyopt_blob__u64(p + 16);
  if (length > (uint64_t)size)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_TRUNCATED, "truncated: expected %llu bytes, got %llu",
                              (unsigned long long)length, (unsigned long long)size);
  if (length < (uint64_t)size)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_LENGTH, "trailing data: expected %llu bytes, got %llu",
                              (unsigned long long)length, (unsigned long long)size);
  if (size < POLYOPT_BLOB_HEADER_SIZE + POLYOPT_BLOB_CHECKSUM_SIZE)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_LENGTH, "length %llu is below the smallest blob (%u bytes)",
                              (unsigned long long)length, POLYOPT_BLOB_HEADER_SIZE + POLYOPT_BLOB_CHECKSUM_SIZE);
  stored_sum = polyopt_blob__u64(p + size - POLYOPT_BLOB_CHECKSUM_SIZE);
  if (polyopt_blob_fnv1a64(p, size - POLYOPT_BLOB_CHECKSUM_SIZE) != stored_sum)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CHECKSUM, "checksum mismatch (the file is damaged)");

  /* The fixed header fields. */
  num_vars = polyopt_blob__u32(p + 24);
  degree = polyopt_blob__u32(p + 28);
  flags = polyopt_blob__u32(p + 32);
  num_apertures = polyopt_blob__u32(p + 36);
  lambda0 = polyopt_blob__f64(p + 40);
  image_distance = polyopt_blob__f64(p + 48);
  output_dir = polyopt_blob__f64(p + 56);
  if (num_vars != 4 && num_vars != 5)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CONTENT, "variable count %lu is not supported (4 or 5)",
                              (unsigned long)num_vars);
  if (degree < 1 || degree > POLYOPT_BLOB_MAX_DEGREE)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CONTENT, "degree %lu is out of range (1 to %d)",
                              (unsigned long)degree, POLYOPT_BLOB_MAX_DEGREE);
  if ((flags & ~(POLYOPT_BLOB_FLAG_REVERSE | POLYOPT_BLOB_FLAG_LAMBERT | POLYOPT_BLOB_FLAG_FITTED |
                 POLYOPT_BLOB_FLAG_PUPIL_ANGLE | (version >= 5u ? POLYOPT_BLOB_FLAG_GHOSTS : 0u) |
                 (version >= 6u ? POLYOPT_BLOB_FLAG_RIM_STRETCH : 0u))) != 0)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CONTENT,
                              "unknown flags 0x%lx (reverse 0x1, lambert 0x2, fitted 0x4, pupil and angle 0x8%s%s)",
                              (unsigned long)flags, version >= 5u ? ", ghosts 0x10" : "",
                              version >= 6u ? ", rim stretch 0x20" : "");
  if ((flags & POLYOPT_BLOB_FLAG_RIM_STRETCH) && !(flags & POLYOPT_BLOB_FLAG_PUPIL_ANGLE))
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CONTENT,
                              "flags 0x%lx: the rim stretch (0x20) needs the pupil and angle variables (0x8)",
                              (unsigned long)flags);
  if (!(isfinite(lambda0) && lambda0 > 0))
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CONTENT, "lambda0 %g nm is not a positive finite wavelength",
                              lambda0);
  if (!isfinite(image_distance))
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CONTENT, "image distance %g mm is not finite", image_distance);
  if (output_dir != 1.0 && output_dir != -1.0)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_BAD_CONTENT, "output direction %g is neither 1 nor -1", output_dir);
  /* An aperture takes at least 24 bytes (surface, flags, radius, two term counts). */
  if (num_apertures > (size - POLYOPT_BLOB_HEADER_SIZE - POLYOPT_BLOB_CHECKSUM_SIZE) / 24)
    return polyopt_blob__fail(
        &r, POLYOPT_BLOB_BAD_CONTENT, "aperture count %lu does not fit in the %lu bytes of content",
        (unsigned long)num_apertures, (unsigned long)(size - POLYOPT_BLOB_HEADER_SIZE - POLYOPT_BLOB_CHECKSUM_SIZE));

  /* First pass: validate the content and count what it needs. */
  r.num_vars = (int)num_vars;
  r.degree = (int)degree;
  r.fitted = (flags & POLYOPT_BLOB_FLAG_FITTED) != 0;
  r.pupil_angle = (flags & POLYOPT_BLOB_FLAG_PUPIL_ANGLE) != 0;
  r.rim_stretch = (flags & POLYOPT_BLOB_FLAG_RIM_STRETCH) != 0;
  r.ghosts = (flags & POLYOPT_BLOB_FLAG_GHOSTS) != 0;
  r.pos = POLYOPT_BLOB_HEADER_SIZE - 4; /* the name length is the last header field */
  r.end = size - POLYOPT_BLOB_CHECKSUM_SIZE;
  r.seen = (unsigned char*)calloc((size_t)1 << (4 * num_vars - 3), 1);
  if (!r.seen) return polyopt_blob__fail(&r, POLYOPT_BLOB_OUT_OF_MEMORY, "out of memory");
  status = polyopt_blob__read_content(&r, blob, num_apertures, NULL, NULL);
  free(r.seen);
  r.seen = NULL;
  if (status != POLYOPT_BLOB_OK) {
    memset(blob, 0, sizeof *blob);
    return status;
  }

  /* One allocation: the apertures, the coefficients, the exponents, the name. Every size is
   * bounded by the blob's size, so none of these sums overflows. */
  aperture_bytes = (size_t)num_apertures * sizeof(polyopt_blob_aperture);
  coefficient_offset = (aperture_bytes + 15) / 16 * 16;
  exponent_offset = coefficient_offset + r.total_terms * sizeof(double);
  name_offset = exponent_offset + r.total_terms * num_vars;
  total = name_offset + polyopt_blob__u32(p + 64) + 1;
  storage = (unsigned char*)malloc(total);
  if (!storage)
    return polyopt_blob__fail(&r, POLYOPT_BLOB_OUT_OF_MEMORY, "out of memory (%lu bytes)", (unsigned long)total);
  if (r.num_ghosts > 0) {
    r.ghost_array = (polyopt_blob_ghost*)calloc(r.num_ghosts, sizeof(polyopt_blob_ghost));
    if (!r.ghost_array) {
      free(storage);
      return polyopt_blob__fail(&r, POLYOPT_BLOB_OUT_OF_MEMORY, "out of memory (%lu ghosts)",
                                (unsigned long)r.num_ghosts);
    }
  }

  /* Second pass: store. */
  memset(blob, 0, sizeof *blob);
  blob->storage = storage;
  blob->version = version;
  blob->num_vars = (int)num_vars;
  blob->degree = (int)degree;
  blob->reverse = (flags & POLYOPT_BLOB_FLAG_REVERSE) != 0;
  blob->lambert = (flags & POLYOPT_BLOB_FLAG_LAMBERT) != 0;
  blob->lambda0_nm = lambda0;
  blob->image_distance_mm = image_distance;
  blob->output_dir = output_dir;
  blob->num_apertures = num_apertures;
  blob->apertures = num_apertures ? (const polyopt_blob_aperture*)(void*)storage : NULL;
  /* Set before the second pass fills them, so that polyopt_blob_free releases what it read. */
  blob->num_ghosts = r.num_ghosts;
  blob->ghosts = r.ghost_array;
  r.fill = 1;
  r.pos = POLYOPT_BLOB_HEADER_SIZE - 4;
  r.next_coefficient = (double*)(void*)(storage + coefficient_offset);
  r.next_exponent = (uint8_t*)(storage + exponent_offset);
  status = polyopt_blob__read_content(&r, blob, num_apertures, (polyopt_blob_aperture*)(void*)storage,
                                      (char*)(storage + name_offset));
  if (status != POLYOPT_BLOB_OK) polyopt_blob_free(blob); /* cannot happen: validated above */
  return status;
}

POLYOPT_BLOB_DEF double polyopt_blob_poly_eval(const polyopt_blob_poly* poly, int num_vars, const double* x) {
  double sum = 0;
  uint32_t t;
  for (t = 0; t < poly->num_terms; ++t) {
    const uint8_t* e = poly->exponents + (size_t)t * (size_t)num_vars;
    double m = poly->coefficients[t];
    int v, k;
    for (v = 0; v < num_vars; ++v)
      for (k = 0; k < e[v]; ++k) m *= x[v];
    sum += m;
  }
  return sum;
}

/* The variables of the polynomials for the ray `in`, which must have dx^2 + dy^2 < 1. */
static void polyopt_blob__variables(const polyopt_blob* blob, const double in[5], double x[5]) {
  x[0] = in[0];
  x[1] = in[1];
  x[2] = in[2];
  x[3] = in[3];
  x[4] = blob->num_vars == 5 ? in[4] - blob->lambda0_nm : 0.0;
  if (blob->pupil_angle) {
    const double s2 = x[2] * x[2] + x[3] * x[3], s = sqrt(s2), to_pupil = blob->pupil_mm / sqrt(1.0 - s2);
    const double g = s > 1e-4 ? asin(s) / s : 1.0 + s2 / 6.0;
    x[0] += to_pupil * in[2];
    x[1] += to_pupil * in[3];
    x[2] *= g;
    x[3] *= g;
  }
  if (blob->rim_stretch > 0) {
    const double b1 = 1.0 + blob->rim_stretch;
    const double q = (x[0] * x[0] + x[1] * x[1]) / (blob->rim_mm * blob->rim_mm);
    const double k = sqrt(2.0 / (b1 + sqrt(fmax(b1 * b1 - 4.0 * blob->rim_stretch * q, 0.0))));
    x[0] *= k;
    x[1] *= k;
  }
}

POLYOPT_BLOB_DEF int polyopt_blob_in_domain(const polyopt_blob* blob, const double in[5]) {
  double x[5];
  int v;
  if (!blob->fitted) return 1;
  if (!(in[2] * in[2] + in[3] * in[3] < 1.0)) return 0;
  polyopt_blob__variables(blob, in, x);
  for (v = 0; v < blob->num_vars; ++v)
    if (!(x[v] >= blob->domain_lo[v] && x[v] <= blob->domain_hi[v])) return 0;
  return 1;
}

POLYOPT_BLOB_DEF int polyopt_blob_eval(const polyopt_blob* blob, const double in[5], double out[4],
                                       double* transmittance) {
  double x[5], result[4], t;
  uint32_t a;
  int i;
  /* The input ray must be a ray. */
  for (i = 0; i < blob->num_vars; ++i)
    if (!isfinite(i == 4 ? in[4] - blob->lambda0_nm : in[i])) goto blocked;
  if (!(in[2] * in[2] + in[3] * in[3] < 1.0)) goto blocked;
  polyopt_blob__variables(blob, in, x);

  /* Each aperture: the position on its surface within the radius and outside the central
   * obscuration, where there is one (a NaN fails too). */
  for (a = 0; a < blob->num_apertures; ++a) {
    const polyopt_blob_aperture* ap = &blob->apertures[a];
    double px = polyopt_blob_poly_eval(&ap->x, blob->num_vars, x);
    double py = polyopt_blob_poly_eval(&ap->y, blob->num_vars, x);
    double r2 = px * px + py * py;
    if (!(r2 <= ap->radius * ap->radius)) goto blocked;
    if (ap->obscuration > 0 && !(r2 >= ap->obscuration * ap->obscuration)) goto blocked;
  }

  for (i = 0; i < 4; ++i) {
    result[i] = polyopt_blob_poly_eval(&blob->main[i], blob->num_vars, x);
    if (!isfinite(result[i])) goto blocked;
  }
  if (result[2] * result[2] + result[3] * result[3] >= 1.0) goto blocked; /* not a direction */
  t = polyopt_blob_poly_eval(&blob->modulation, blob->num_vars, x);
  if (!isfinite(t)) goto blocked;
  for (i = 0; i < 4; ++i) out[i] = result[i];
  *transmittance = t;
  return 1;

blocked:
  for (i = 0; i < 4; ++i) out[i] = (double)NAN;
  *transmittance = (double)NAN;
  return 0;
}

POLYOPT_BLOB_DEF double polyopt_blob_poly_eval_gradient(const polyopt_blob_poly* poly, int num_vars, const double* x,
                                                        double grad[4]) {
  double sum = 0;
  uint32_t t;
  int v;
  for (v = 0; v < 4; ++v) grad[v] = 0;
  for (t = 0; t < poly->num_terms; ++t) {
    const uint8_t* e = poly->exponents + (size_t)t * (size_t)num_vars;
    double power[5] = {1, 1, 1, 1, 1}, lower[5] = {1, 1, 1, 1, 1}, m = poly->coefficients[t];
    int k;
    /* x^e and x^(e-1) per variable; the derivative by v is m with power[v] replaced by e lower[v]. */
    for (v = 0; v < num_vars; ++v) {
      for (k = 0; k < e[v]; ++k) {
        lower[v] = power[v];
        power[v] *= x[v];
      }
    }
    {
      double value = m;
      for (v = 0; v < num_vars; ++v) value *= power[v];
      sum += value;
    }
    for (v = 0; v < 4; ++v) {
      double d;
      int w;
      if (e[v] == 0) continue;
      d = m * e[v] * lower[v];
      for (w = 0; w < num_vars; ++w)
        if (w != v) d *= power[w];
      grad[v] += d;
    }
  }
  return sum;
}

/* Solves a x = b (n <= 4) in place by Gaussian elimination with partial pivoting; 0 if singular. */
static int polyopt_blob__solve(int n, double a[4][4], double b[4], double* det) {
  int c, r, k;
  *det = 1;
  for (c = 0; c < n; ++c) {
    int best = c;
    for (r = c + 1; r < n; ++r)
      if (fabs(a[r][c]) > fabs(a[best][c])) best = r;
    if (!(fabs(a[best][c]) > 0)) return 0;
    if (best != c) {
      double t;
      for (k = 0; k < n; ++k) {
        t = a[c][k];
        a[c][k] = a[best][k];
        a[best][k] = t;
      }
      t = b[c];
      b[c] = b[best];
      b[best] = t;
      *det = -*det;
    }
    *det *= a[c][c];
    for (r = c + 1; r < n; ++r) {
      const double m = a[r][c] / a[c][c];
      for (k = c; k < n; ++k) a[r][k] -= m * a[c][k];
      b[r] -= m * b[c];
    }
  }
  for (r = n - 1; r >= 0; --r) {
    for (k = r + 1; k < n; ++k) b[r] -= a[r][k] * b[k];
    b[r] /= a[r][r];
  }
  return 1;
}

/* The residual F (sensor position - target for a forward blob, stop position - target) and its
 * Jacobian at the unknowns z, with the derivatives of the sensor direction in kd[2][4]. */
static void polyopt_blob__sample_residual(const polyopt_blob* blob, const polyopt_blob_aperture* stop,
                                          const double z[4], const double sensor[2], const double target[2],
                                          double x[5], double f[4], double j[4][4], double kd[2][4]) {
  double g[4];
  int row = 0, v, n = blob->reverse ? 2 : 4, first = blob->reverse ? 2 : 0;
  if (blob->reverse) {
    x[0] = sensor[0], x[1] = sensor[1], x[2] = z[0], x[3] = z[1];
  } else {
    for (v = 0; v < 4; ++v) x[v] = z[v];
    f[0] = polyopt_blob_poly_eval_gradient(&blob->main[0], blob->num_vars, x, g) - sensor[0];
    for (v = 0; v < 4; ++v) j[0][v] = g[v];
    f[1] = polyopt_blob_poly_eval_gradient(&blob->main[1], blob->num_vars, x, g) - sensor[1];
    for (v = 0; v < 4; ++v) j[1][v] = g[v];
    (void)polyopt_blob_poly_eval_gradient(&blob->main[2], blob->num_vars, x, kd[0]);
    (void)polyopt_blob_poly_eval_gradient(&blob->main[3], blob->num_vars, x, kd[1]);
    row = 2;
  }
  f[row] = polyopt_blob_poly_eval_gradient(&stop->x, blob->num_vars, x, g) - target[0];
  for (v = 0; v < n; ++v) j[row][v] = g[v + first];
  f[row + 1] = polyopt_blob_poly_eval_gradient(&stop->y, blob->num_vars, x, g) - target[1];
  for (v = 0; v < n; ++v) j[row + 1][v] = g[v + first];
}

POLYOPT_BLOB_DEF int polyopt_blob_sample_aperture(const polyopt_blob* blob, const double sensor[2],
                                                  const double stop[2], double lambda_nm, double stop_scale,
                                                  double ray[4], double* weight, int* iterations) {
  const polyopt_blob_aperture* ap = NULL;
  const int n = blob->reverse ? 2 : 4, di = blob->reverse ? 0 : 2; /* di: where dx, dy are among z */
  const double tolerance = 1e-8;                                   /* mm, on every residual */
  double z[4] = {0, 0, 0, 0}, x[5], f[4], j[4][4], kd[2][4], target[2], radius, det, merit;
  double traced[4], t, in[5];
  uint32_t a;
  int it, k, v, converged = 0;
  for (k = 0; k < 4; ++k) ray[k] = (double)NAN;
  *weight = 0;
  *iterations = 0;
  for (a = 0; a < blob->num_apertures; ++a)
    if (blob->apertures[a].stop) ap = &blob->apertures[a];
  if (!ap || !isfinite(sensor[0]) || !isfinite(sensor[1]) || !(lambda_nm > 0) ||
      !(stop[0] * stop[0] + stop[1] * stop[1] <= 1) || !(stop_scale > 0 && stop_scale <= 1))
    return 3;
  radius = ap->radius * stop_scale;
  target[0] = stop[0] * radius;
  target[1] = stop[1] * radius;
  x[4] = blob->num_vars == 5 ? lambda_nm - blob->lambda0_nm : 0.0;
  memset(kd, 0, sizeof kd);
  polyopt_blob__sample_residual(blob, ap, z, sensor, target, x, f, j, kd);
  /* The paraxial guess: one full step from the axis ray solves the linear part. */
  {
    double step[4];
    for (k = 0; k < n; ++k) step[k] = -f[k];
    if (polyopt_blob__solve(n, j, step, &det) && step[di] * step[di] + step[di + 1] * step[di + 1] < 1)
      for (k = 0; k < n; ++k) z[k] = step[k];
  }
  polyopt_blob__sample_residual(blob, ap, z, sensor, target, x, f, j, kd);
  for (it = 0; it <= 30; ++it) {
    double worst = 0, step[4], alpha = 1;
    int accepted = 0, halving;
    for (k = 0; k < n; ++k) {
      if (!isfinite(f[k]))
        worst = (double)NAN;
      else if (fabs(f[k]) > worst)
        worst = fabs(f[k]);
    }
    if (!isfinite(worst)) break;
    if (worst < tolerance) {
      converged = 1;
      *iterations = it;
      break;
    }
    if (it == 30) break;
    for (k = 0; k < n; ++k) step[k] = -f[k];
    if (!polyopt_blob__solve(n, j, step, &det)) break;
    merit = 0;
    for (k = 0; k < n; ++k) merit += f[k] * f[k];
    /* Damped: the full step when it lowers |F|^2, else halved, never out of the directions. */
    for (halving = 0; halving < 12 && !accepted; ++halving, alpha *= 0.5) {
      double zt[4], ft[4], jt[4][4], kt[2][4], mt = 0;
      for (k = 0; k < n; ++k) zt[k] = z[k] + alpha * step[k];
      for (k = n; k < 4; ++k) zt[k] = 0;
      /* A direction (or, in the pupil and angle variables, an angle below 90 degrees). */
      if (!(zt[di] * zt[di] + zt[di + 1] * zt[di + 1] < (blob->pupil_angle ? 2.4674011002723395 : 1.0))) continue;
      memset(kt, 0, sizeof kt);
      polyopt_blob__sample_residual(blob, ap, zt, sensor, target, x, ft, jt, kt);
      for (k = 0; k < n; ++k) mt += ft[k] * ft[k];
      if (isfinite(mt) && mt < (1 - 1e-4 * alpha) * merit) {
        accepted = 1;
        memcpy(z, zt, sizeof z);
        memcpy(f, ft, sizeof f);
        memcpy(j, jt, sizeof j);
        memcpy(kd, kt, sizeof kd);
      }
    }
    if (!accepted) break;
  }
  if (!converged) return 1;
  polyopt_blob__sample_residual(blob, ap, z, sensor, target, x, f, j, kd);
  /* The rims and the transmittance, as polyopt_blob_eval sees the ray. */
  in[0] = x[0], in[1] = x[1], in[2] = x[2], in[3] = x[3], in[4] = lambda_nm;
  if (blob->pupil_angle) { /* Newton ran in the fit's variables: back to the ray */
    const double theta = sqrt(in[2] * in[2] + in[3] * in[3]);
    if (blob->rim_stretch > 0) { /* the stretched pupil position first */
      const double rim_t = (in[0] * in[0] + in[1] * in[1]) / (blob->rim_mm * blob->rim_mm);
      const double rim_k = sqrt(fmax(1.0 + blob->rim_stretch - blob->rim_stretch * rim_t, 0.0));
      in[0] *= rim_k;
      in[1] *= rim_k;
    }
    const double g = theta > 1e-4 ? sin(theta) / theta : 1.0 - theta * theta / 6.0, dz = cos(theta);
    in[2] *= g;
    in[3] *= g;
    in[0] -= blob->pupil_mm * in[2] / dz;
    in[1] -= blob->pupil_mm * in[3] / dz;
  }
  if (!polyopt_blob_eval(blob, in, traced, &t)) return 2;
  if (blob->lambert) t /= sqrt(1 - traced[2] * traced[2] - traced[3] * traced[3]);
  if (blob->reverse) {
    *weight = 3.14159265358979323846 * t * radius * radius / fabs(j[0][0] * j[1][1] - j[0][1] * j[1][0]);
  } else {
    /* d(dx, dy at the sensor)/d(u, v) = K J^-1 [0 0; 0 0; r 0; 0 r]. */
    double cu[4] = {0, 0, 0, 0}, cv[4] = {0, 0, 0, 0}, jc[4][4], m[2][2];
    cu[2] = radius;
    cv[3] = radius;
    memcpy(jc, j, sizeof jc);
    if (!polyopt_blob__solve(4, jc, cu, &det)) return 1;
    memcpy(jc, j, sizeof jc);
    if (!polyopt_blob__solve(4, jc, cv, &det)) return 1;
    for (k = 0; k < 2; ++k) {
      m[k][0] = m[k][1] = 0;
      for (v = 0; v < 4; ++v) {
        m[k][0] += kd[k][v] * cu[v];
        m[k][1] += kd[k][v] * cv[v];
      }
    }
    *weight = 3.14159265358979323846 * t * fabs(m[0][0] * m[1][1] - m[0][1] * m[1][0]);
  }
  if (!isfinite(*weight)) {
    *weight = 0;
    return 1;
  }
  for (k = 0; k < 4; ++k) ray[k] = in[k];
  return 0;
}

#ifdef __cplusplus
}
#endif

#endif /* POLYOPT_BLOB_IMPLEMENTATION_DONE */
#endif /* POLYOPT_BLOB_IMPLEMENTATION */
