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
#define MAX_EXTINCTION 64
#define MEDIUM_REALS (1 + 2 * MAX_EXTINCTION)
#define MAX_LAYERS 16
#define COATING_REALS (1 + 2 * MAX_LAYERS)
#define FAR_SIDE_REALS (1 + 2 + MAX_COEFFICIENTS)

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

// Absorption coefficient alpha = 4 pi k / lambda (1/mm, lambda in mm) of the medium record `m`
// (a count, then (lambda in um, k) pairs in ascending lambda; count 0 = transparent): k linear
// between the table's wavelengths, constant beyond its ends, as in src/optics/material.h.
real absorption_coefficient(__global const real* m, real lambda_nm) {
  const int count = min((int)m[0], MAX_EXTINCTION);
  if (count <= 0) return R(0.0);
  __global const real* e = m + 1;
  const real L = lambda_nm * R(1e-3);
  real k;
  if (L <= e[0]) {
    k = e[1];
  } else if (L >= e[2 * (count - 1)]) {
    k = e[2 * count - 1];
  } else {
    int j = 1;
    while (e[2 * j] <= L) ++j;
    const real l0 = e[2 * (j - 1)], k0 = e[2 * (j - 1) + 1], l1 = e[2 * j], k1 = e[2 * j + 1];
    k = k0 + (L - l0) * ((k1 - k0) / (l1 - l0));
  }
  return k * R(12.566370614359172) / (lambda_nm * R(1e-6));
}

// Complex numbers for the thin-film matrices.
typedef struct {
  real re, im;
} complex_real;

complex_real c_make(real re, real im) {
  complex_real z;
  z.re = re;
  z.im = im;
  return z;
}
complex_real c_add(complex_real a, complex_real b) { return c_make(a.re + b.re, a.im + b.im); }
complex_real c_mul(complex_real a, complex_real b) {
  return c_make(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re);
}
complex_real c_div(complex_real a, complex_real b) {
  const real d = b.re * b.re + b.im * b.im;
  return c_make((a.re * b.re + a.im * b.im) / d, (a.im * b.re - a.re * b.im) / d);
}
complex_real c_scale(complex_real a, real s) { return c_make(a.re * s, a.im * s); }
// The root of a real number: imaginary for a negative one (an evanescent wave).
complex_real c_sqrt_of_real(real x) { return x >= R(0.0) ? c_make(sqrt(x), R(0.0)) : c_make(R(0.0), sqrt(-x)); }
complex_real c_cos(complex_real z) { return c_make(cos(z.re) * cosh(z.im), -sin(z.re) * sinh(z.im)); }
complex_real c_sin(complex_real z) { return c_make(sin(z.re) * cosh(z.im), cos(z.re) * sinh(z.im)); }

// Power transmittance of one polarisation (p != 0: p) through the coating record `coat` (a
// layer count, then (index, thickness in nm) pairs) from index n1 into n2, by the product of the
// layers' characteristic matrices [[cos d, i sin d / eta], [i eta sin d, cos d]]:
// T = 4 eta0 eta_sub / |eta0 B + C|^2 with [B, C] = M [1, eta_sub]; the reflectance
// |(eta0 B - C) / (eta0 B + C)|^2 in *reflectance.
real film_power(__global const real* coat, real n1, real n2, real cos_i, real cos_t, real lambda_nm, int p,
                real* reflectance) {
  const int count = min((int)coat[0], MAX_LAYERS);
  const real sin2_i = R(1.0) - cos_i * cos_i;
  const real eta0 = p ? n1 / cos_i : n1 * cos_i;
  const real eta_sub = p ? n2 / cos_t : n2 * cos_t;
  const complex_real one = c_make(R(1.0), R(0.0)), zero = c_make(R(0.0), R(0.0)), i_unit = c_make(R(0.0), R(1.0));
  complex_real m11 = one, m12 = zero, m21 = zero, m22 = one;
  for (int j = 0; j < count; ++j) {
    const real n = coat[1 + 2 * j], d = coat[2 + 2 * j];
    real cos2 = R(1.0) - (n1 / n) * (n1 / n) * sin2_i;
    if (cos2 == R(0.0)) cos2 = R(1e-30);  // off the layer's critical angle, where 0 / 0
    const complex_real cos_j = c_sqrt_of_real(cos2);
    const complex_real delta = c_scale(cos_j, R(6.283185307179586) * n * d / lambda_nm);
    const complex_real eta = p ? c_div(c_make(n, R(0.0)), cos_j) : c_scale(cos_j, n);
    const complex_real a = c_cos(delta);
    const complex_real b = c_div(c_mul(i_unit, c_sin(delta)), eta);
    const complex_real c = c_mul(c_mul(i_unit, eta), c_sin(delta));
    const complex_real n11 = c_add(c_mul(m11, a), c_mul(m12, c)), n12 = c_add(c_mul(m11, b), c_mul(m12, a));
    const complex_real n21 = c_add(c_mul(m21, a), c_mul(m22, c)), n22 = c_add(c_mul(m21, b), c_mul(m22, a));
    m11 = n11;
    m12 = n12;
    m21 = n21;
    m22 = n22;
  }
  const complex_real B = c_add(m11, c_scale(m12, eta_sub)), C = c_add(m21, c_scale(m22, eta_sub));
  const complex_real sum = c_add(c_scale(B, eta0), C), difference = c_add(c_scale(B, eta0), c_scale(C, R(-1.0)));
  const real sum2 = sum.re * sum.re + sum.im * sum.im;
  *reflectance = (difference.re * difference.re + difference.im * difference.im) / sum2;
  return R(4.0) * eta0 * eta_sub / sum2;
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

__kernel void trace_exact(__global const real* surfaces, __global const real* media,
                          __global const real* coatings, __global const real* far_sides, int n_surfaces,
                          real image_distance,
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
  // The geometric path in the medium before the current surface, from the previous hit point.
  real path = R(0.0);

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
    // Beer-Lambert over the path through the medium before this surface (hit to hit).
    if (i > 0) {
      const real alpha = absorption_coefficient(media + (size_t)(i - 1) * MEDIUM_REALS, lambda_nm);
      if (alpha != R(0.0)) transmittance *= exp(-alpha * (path + t));
    }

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
        // A ghost's reflection off an interface: its reflectance against the far side's medium
        // (all of the light beyond the critical angle).
        __global const real* far_side = far_sides + (size_t)i * FAR_SIDE_REALS;
        if (far_side[0] != R(0.0)) {
          const real n_far = refractive_index(far_side + 1, lambda_nm);
          const real cos_i = fabs(mu);
          const real cos2_t = R(1.0) - (n1 / n_far) * (n1 / n_far) * (R(1.0) - mu * mu);
          if (cos2_t > R(0.0)) {
            const real cos_t = sqrt(cos2_t);
            __global const real* coat = coatings + (size_t)i * COATING_REALS;
            real rs, rp;
            film_power(coat, n1, n_far, cos_i, cos_t, lambda_nm, 0, &rs);
            film_power(coat, n1, n_far, cos_i, cos_t, lambda_nm, 1, &rp);
            transmittance *= (rs + rp) * R(0.5);
          }
        }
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
        __global const real* coat = coatings + (size_t)i * COATING_REALS;
        if (coat[0] > R(0.0)) {
          real unused;
          transmittance *= (film_power(coat, n1, n2, cos_i, cos_t, lambda_nm, 0, &unused) +
                            film_power(coat, n1, n2, cos_i, cos_t, lambda_nm, 1, &unused)) *
                           R(0.5);
        } else {
          const real rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
          const real rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
          transmittance *= R(1.0) - (rs * rs + rp * rp) * R(0.5);
        }
        const real g = (mu >= R(0.0) ? cos_t : -cos_t) - eta * mu;
        dx = eta * dx + g * Nx;
        dy = eta * dy + g * Ny;
        dz = eta * dz + g * Nz;
      }
    }

    // On to the next vertex plane (the image plane after the last surface).
    const real next = i + 1 < n_surfaces ? s[S_THICKNESS] : image_distance;
    const real advance = (next - pz) / dz;
    path = advance;
    x = px + advance * dx;
    y = py + advance * dy;
    if (!isfinite(x) || !isfinite(y)) {
      // Travelling parallel to the planes: the ray never reaches the next one.
      write_blocked(out, REASON_MISS, i);
      return;
    }
    n1 = n2;
  }
  if (n_surfaces > 0) {
    // ... and through the medium after the last surface to the image plane.
    const real alpha = absorption_coefficient(media + (size_t)(n_surfaces - 1) * MEDIUM_REALS, lambda_nm);
    if (alpha != R(0.0)) transmittance *= exp(-alpha * path);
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
