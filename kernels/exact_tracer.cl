// The exact sequential ray tracer in OpenCL C 1.2: one work item per ray.
//
// An implementation independent of the C++ tracer (src/optics/tracer.cpp) that follows the same
// conventions (docs/conventions.md), so that a formula error in one shows up against the other.
// The record layouts of the buffers are in docs/device-layout.md.
//
// Precision: double by default; compile with -DREAL=float for the float variant (then the
// asphere's Newton tolerance is relative to float resolution, see NEWTON_TOLERANCE).

#define POLYOPT_REAL_float 1
#define POLYOPT_REAL_double 2
#define POLYOPT_CAT(a, b) a##b
#define POLYOPT_XCAT(a, b) POLYOPT_CAT(a, b)

#if !defined(REAL) || POLYOPT_XCAT(POLYOPT_REAL_, REAL) == POLYOPT_REAL_double
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#undef REAL
#define REAL double
#define R(x) x
// conventions.md: Newton stops once the step is below 1e-12 mm.
#define NEWTON_TOLERANCE(t) 1e-12
#else
#define R(x) x##f
// A float cannot resolve 1e-12 mm; stop at a few units of float resolution of the lengths involved.
#define NEWTON_TOLERANCE(t) (8e-6f * (1.0f + fabs(t)))
#endif

typedef REAL real;

// Record sizes and offsets (docs/device-layout.md).
#define SURFACE_REALS 41
#define RAY_IN_REALS 5
#define RAY_OUT_REALS 8
#define S_CURVATURE 0
#define S_CONIC 1
#define S_THICKNESS 2
#define S_SEMI_DIAMETER 3
#define S_PROFILE 4
#define S_REFLECT 5
#define S_STOP 6
#define S_N_ASPHERIC 7
#define S_ASPHERIC 8
#define S_FORMULA 16
#define S_N_COEFFICIENTS 17
#define S_COEFFICIENTS 18
#define S_OBSCURATION 40
#define MAX_ASPHERIC 8
#define MAX_COEFFICIENTS 22

#define PROFILE_CYLINDRICAL_X 1
#define PROFILE_CYLINDRICAL_Y 2

#define REASON_NONE 0
#define REASON_MISS 1
#define REASON_TIR 2
#define REASON_RIM 3
#define REASON_STOP 4
#define REASON_NEWTON 5
#define REASON_INVALID_RAY 6

#define NEWTON_MAX_STEPS 32

// base^exponent by repeated multiplication (exponent an integer, as in material.h).
real integer_power(real base, int exponent) {
  const int m = exponent < 0 ? -exponent : exponent;
  real result = R(1.0);
  for (int i = 0; i < m; ++i) result *= base;
  return exponent < 0 ? R(1.0) / result : result;
}

// Refractive index of the medium described at `m` (the formula and coefficients of a surface
// record) at `lambda_nm`; L = lambda / 1000 in micrometres inside the formulas.
real refractive_index(__global const real* m, real lambda_nm) {
  const int formula = (int)m[0];
  const int count = min((int)m[1], MAX_COEFFICIENTS);
  __global const real* c = m + 2;
  const real L = lambda_nm * R(1e-3);
  if (formula == 0) return c[0];
  if (formula == 3) return c[0] + c[1] / (L * L);
  if (formula == 1) {
    // Sellmeier: n^2 = 1 + c0 + sum_i c[2i-1] L^2 / (L^2 - c[2i])
    const real L2 = L * L;
    real n2 = R(1.0) + c[0];
    for (int i = 1; i + 1 < count; i += 2) n2 += c[i] * L2 / (L2 - c[i + 1]);
    return sqrt(n2);
  }
  if (formula == 2) {
    // Power series: n^2 = c0 + sum_i c[2i-1] L^c[2i]
    real n2 = c[0];
    for (int i = 1; i + 1 < count; i += 2) n2 += c[i] * integer_power(L, (int)round(c[i + 1]));
    return sqrt(n2);
  }
  if (formula == 4) {
    // Herzberger: n = c0 + c1 M + c2 M^2 + c3 L^2 + c4 L^4 + c5 L^6, M = 1 / (L^2 - 0.028)
    const real L2 = L * L;
    const real M = R(1.0) / (L2 - R(0.028));
    return c[0] + c[1] * M + c[2] * M * M + c[3] * L2 + c[4] * L2 * L2 + c[5] * L2 * L2 * L2;
  }
  if (formula == 5) return c[0] + c[1] / L + c[2] / (L * L * L * sqrt(L));  // Conrady
  if (formula == 6) {
    // Two resonances and a power term: n^2 = c0 + c1 / (L^2 - c2) + c3 L^2 / (L^2 - c4) + c5 L^2
    const real L2 = L * L;
    return sqrt(c[0] + c[1] / (L2 - c[2]) + c[3] * L2 / (L2 - c[4]) + c[5] * L2);
  }
  return NAN;
}

// The sag z(r2) of a conic plus even asphere, and dz/d(r2) in `slope`; NaN outside the conic.
real sag(real c, real k, int n_aspheric, __global const real* A, real r2, real* slope) {
  const real root = sqrt(R(1.0) - (R(1.0) + k) * c * c * r2);
  real z = c * r2 / (R(1.0) + root);
  // d/dr2 [c r2 / (1 + sqrt(1 - (1 + k) c^2 r2))] = c / (2 sqrt(...))
  real dz = c / (R(2.0) * root);
  // sum_j A_{2j+4} r2^(j+2) and its derivative, by Horner's rule from the highest term.
  real poly = R(0.0), dpoly = R(0.0);
  for (int j = n_aspheric - 1; j >= 0; --j) {
    poly = poly * r2 + A[j];
    dpoly = dpoly * r2 + (real)(j + 2) * A[j];
  }
  z += poly * r2 * r2;
  dz += dpoly * r2;
  *slope = dz;
  return z;
}

void write_blocked(__global real* out, int reason, int surface) {
  for (int i = 0; i < 5; ++i) out[i] = NAN;
  out[5] = R(0.0);
  out[6] = (real)reason;
  out[7] = (real)surface;
}

__kernel void trace_exact(__global const real* surfaces, int n_surfaces, real image_distance,
                          int lambert, __global const real* rays_in, __global real* rays_out,
                          int n_rays) {
  const int gid = (int)get_global_id(0);
  if (gid >= n_rays) return;
  __global const real* in = rays_in + (size_t)gid * RAY_IN_REALS;
  __global real* out = rays_out + (size_t)gid * RAY_OUT_REALS;

  // The ray on the vertex plane of the current surface, its unit direction (dx, dy, dz).
  real x = in[0], y = in[1], dx = in[2], dy = in[3];
  const real lambda_nm = in[4];
  if (!(isfinite(x) && isfinite(y) && isfinite(dx) && isfinite(dy) && isfinite(lambda_nm)) ||
      dx * dx + dy * dy >= R(1.0)) {
    write_blocked(out, REASON_INVALID_RAY, -1);
    return;
  }
  real dz = sqrt(R(1.0) - dx * dx - dy * dy);
  real n1 = R(1.0);  // air before the first surface
  real transmittance = R(1.0);

  for (int i = 0; i < n_surfaces; ++i) {
    __global const real* s = surfaces + (size_t)i * SURFACE_REALS;
    const real c = s[S_CURVATURE];
    const real k = s[S_CONIC];
    const real semi_diameter = s[S_SEMI_DIAMETER];
    const real obscuration = s[S_OBSCURATION];
    const int profile = (int)s[S_PROFILE];
    const bool reflect = s[S_REFLECT] != R(0.0);
    const bool stop = s[S_STOP] != R(0.0);
    const int n_aspheric = clamp((int)s[S_N_ASPHERIC], 0, MAX_ASPHERIC);
    __global const real* A = s + S_ASPHERIC;
    // The rho^2 of the profile is u^2 + v^2 with (u, v) = (x, y), (x, 0) or (0, y).
    const real ux = profile == PROFILE_CYLINDRICAL_Y ? R(0.0) : R(1.0);
    const real uy = profile == PROFILE_CYLINDRICAL_X ? R(0.0) : R(1.0);

    const real n2 = refractive_index(s + S_FORMULA, lambda_nm);
    if (!isfinite(n2) || !(n2 > R(0.0))) {
      write_blocked(out, REASON_INVALID_RAY, i);
      return;
    }

    // Intersect: p(t) = (x, y, 0) + t d in the surface's local frame (vertex at the origin).
    real t = R(0.0);
    if (!stop) {
      // The quadric's root nearest the vertex: a t^2 - 2 B t + C = 0.
      const real a = c * (ux * dx * dx + uy * dy * dy + (R(1.0) + k) * dz * dz);
      const real B = dz - c * (ux * x * dx + uy * y * dy);
      const real C = c * (ux * x * x + uy * y * y);
      const real disc = B * B - a * C;
      real t_quadric = NAN;
      if (disc >= R(0.0)) {
        const real denominator = B + (B >= R(0.0) ? sqrt(disc) : -sqrt(disc));
        t_quadric = C == R(0.0) ? R(0.0) : C / denominator;
      }
      if (n_aspheric == 0) {
        if (!isfinite(t_quadric)) {
          write_blocked(out, REASON_MISS, i);
          return;
        }
        t = t_quadric;
      } else {
        // Newton on f(t) = z(t) - sag(rho^2(t)), from the quadric's root (or the vertex plane).
        t = isfinite(t_quadric) ? t_quadric : R(0.0);
        bool converged = false;
        for (int step = 0; step < NEWTON_MAX_STEPS && !converged; ++step) {
          const real px = x + t * dx, py = y + t * dy;
          const real r2 = ux * px * px + uy * py * py;
          real slope;
          const real f = t * dz - sag(c, k, n_aspheric, A, r2, &slope);
          const real df = dz - slope * R(2.0) * (ux * px * dx + uy * py * dy);
          const real delta = f / df;
          if (!isfinite(delta)) break;
          t -= delta;
          converged = fabs(delta) < NEWTON_TOLERANCE(t);
        }
        if (!converged || !isfinite(t)) {
          write_blocked(out, REASON_NEWTON, i);
          return;
        }
      }
    }
    const real px = x + t * dx, py = y + t * dy, pz = t * dz;

    // The rim (or the stop) at the real intersection point, and the central obscuration inside
    // it, reported as the rim is; a point exactly on either edge passes.
    const real r2 = px * px + py * py;
    if (r2 > semi_diameter * semi_diameter || r2 < obscuration * obscuration) {
      write_blocked(out, stop ? REASON_STOP : REASON_RIM, i);
      return;
    }

    if (!stop) {
      // The normal: the gradient of z - sag(rho^2) (of the quadric without aspheric terms).
      real Nx, Ny, Nz;
      if (n_aspheric == 0) {
        Nx = -c * ux * px;
        Ny = -c * uy * py;
        Nz = R(1.0) - c * (R(1.0) + k) * pz;
      } else {
        real slope;
        sag(c, k, n_aspheric, A, ux * px * px + uy * py * py, &slope);
        Nx = -R(2.0) * slope * ux * px;
        Ny = -R(2.0) * slope * uy * py;
        Nz = R(1.0);
      }
      const real norm = sqrt(Nx * Nx + Ny * Ny + Nz * Nz);
      Nx /= norm;
      Ny /= norm;
      Nz /= norm;
      const real mu = dx * Nx + dy * Ny + dz * Nz;

      if (reflect) {
        dx -= R(2.0) * mu * Nx;
        dy -= R(2.0) * mu * Ny;
        dz -= R(2.0) * mu * Nz;
      } else {
        // Snell's law in vector form, and the unpolarised Fresnel transmittance.
        const real eta = n1 / n2;
        const real k2 = R(1.0) - eta * eta * (R(1.0) - mu * mu);
        if (k2 <= R(0.0)) {
          write_blocked(out, REASON_TIR, i);
          return;
        }
        const real cos_t = sqrt(k2);
        const real cos_i = fabs(mu);
        const real rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
        const real rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
        transmittance *= R(1.0) - (rs * rs + rp * rp) * R(0.5);
        const real g = (mu >= R(0.0) ? cos_t : -cos_t) - eta * mu;
        dx = eta * dx + g * Nx;
        dy = eta * dy + g * Ny;
        dz = eta * dz + g * Nz;
      }
    }

    // On to the next vertex plane (the image plane after the last surface).
    const real next = i + 1 < n_surfaces ? s[S_THICKNESS] : image_distance;
    const real advance = (next - pz) / dz;
    x = px + advance * dx;
    y = py + advance * dy;
    if (!isfinite(x) || !isfinite(y)) {
      // Travelling parallel to the planes: the ray never reaches the next one.
      write_blocked(out, REASON_MISS, i);
      return;
    }
    n1 = n2;
  }
  if (n_surfaces == 0) {
    const real advance = image_distance / dz;
    x += advance * dx;
    y += advance * dy;
  }

  if (lambert) transmittance *= fabs(dz);
  out[0] = x;
  out[1] = y;
  out[2] = dx;
  out[3] = dy;
  out[4] = transmittance;
  out[5] = R(1.0);
  out[6] = (real)REASON_NONE;
  out[7] = R(-1.0);
}
