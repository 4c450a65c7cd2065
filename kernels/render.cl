// polyopt render on an OpenCL device (src/render/device_renderer.cpp): appended to the emitted
// OpenCL C of the compiled lens with the prefix "lens", so it calls the one definition of
// lens_sample_aperture_status and lens_trace that every target gets. One work item per pixel
// (lens_render; lens_render_lanes, at the end, takes LENS_LANES pixels per work item);
// the same random numbers (src/render/sample_rng.h) and the same flat scene
// (src/render/scene.h, packed by device_renderer.cpp) as the CPU renderer.

// A scene primitive packed as 16 reals.
#define RENDER_SHAPE 0       // 0 rectangle, 1 disc
#define RENDER_FAR 1         // 1: at infinity, positions are slopes toward the source
#define RENDER_DISTANCE 2    // mm before the first vertex
#define RENDER_CENTRE 3      // x, y
#define RENDER_HALF 5        // half width, half height (disc: radius)
#define RENDER_BOUNDED 7     // 0: the pattern continues past s = +-1
#define RENDER_PATTERN 8     // 0 constant, 1 chart, 2 texture
#define RENDER_TEXEL0 9      // the texture's first texel in `texels` (3 reals each)
#define RENDER_TEX_SIZE 10   // width, height
#define RENDER_RGB 12        // linear radiance, a factor on the pattern
#define RENDER_REALS 16

// SplitMix64's finaliser, as mix64 in sample_rng.h.
ulong render_mix64(ulong z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9UL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBUL;
  return z ^ (z >> 31);
}

// sample_uniform of sample_rng.h: 24 bits, exact in float.
LENS_REAL render_uniform(ulong seed, ulong pixel, ulong sample, uint dim) {
  const ulong h = render_mix64(render_mix64(render_mix64(seed + 0x9E3779B97F4A7C15UL) ^ pixel) ^ (4UL * sample + dim));
  return (LENS_REAL)(h >> 40) * LENS_LITERAL(5.9604644775390625e-08);
}

// pixel_sample of sample_rng.h: sample s of pixel (x, y) as a sensor point (mm; the picture is
// upright, the lens inverts it on the sensor) and a point of the unit disc for the stop.
void render_sample_point(ulong seed, int pixel, int s, int width, int height, LENS_REAL sensor_w, LENS_REAL sensor_h,
                         LENS_REAL sensor[2], LENS_REAL stop[2]) {
  const int x = pixel % width, y = pixel / width;
  const LENS_REAL mid = LENS_LITERAL(0.5);
  sensor[0] = -(((LENS_REAL)x + render_uniform(seed, pixel, s, 0)) / (LENS_REAL)width - mid) * sensor_w;
  sensor[1] = (((LENS_REAL)y + render_uniform(seed, pixel, s, 1)) / (LENS_REAL)height - mid) * sensor_h;
  const LENS_REAL r = sqrt(render_uniform(seed, pixel, s, 2));
  // cos and sin of 2 pi u as cospi and sinpi of 2 u: no argument reduction (4 % of the render
  // with cos and sin).
  const LENS_REAL turns = LENS_LITERAL(2.0) * render_uniform(seed, pixel, s, 3);
  stop[0] = r * cospi(turns);
  stop[1] = r * sinpi(turns);
}

// chart_pattern of scene.cpp.
void render_chart(LENS_REAL cx, LENS_REAL cy, LENS_REAL f[3]) {
  const LENS_REAL white = LENS_LITERAL(0.8), black = LENS_LITERAL(0.03);
  // sqrt, not hypot: the chart's coordinates are of order 1, far from overflow, and PoCL's
  // hypot was 5 % of the render.
  const LENS_REAL r = sqrt(cx * cx + cy * cy);
  f[0] = f[1] = f[2] = white;
  if (r < LENS_LITERAL(0.22)) {
    const LENS_REAL v = sin(LENS_LITERAL(36.0) * atan2(cy, cx)) > LENS_LITERAL(0.0) ? white : black;
    f[0] = f[1] = f[2] = v;
    return;
  }
  const LENS_REAL ax = fabs(cx);
  if (fabs(cy) < LENS_LITERAL(0.06) && ax > LENS_LITERAL(0.3) && ax < LENS_LITERAL(0.9)) {
    const int patch = (int)floor((ax - LENS_LITERAL(0.3)) / LENS_LITERAL(0.2));
    f[0] = f[1] = f[2] = LENS_LITERAL(0.05);
    f[patch < 2 ? patch : 2] = LENS_LITERAL(0.8);
    return;
  }
  const LENS_REAL qx = cx / LENS_LITERAL(0.125), qy = cy / LENS_LITERAL(0.125);
  if (fabs(qx - round(qx)) < LENS_LITERAL(0.06) || fabs(qy - round(qy)) < LENS_LITERAL(0.06)) {
    f[0] = f[1] = f[2] = black;
    return;
  }
  if (r > LENS_LITERAL(0.6) && ((long)floor(qx) + (long)floor(qy)) % 2 == 0) f[0] = f[1] = f[2] = LENS_LITERAL(0.45);
}

// Scene::radiance of scene.cpp: the first primitive (near to far) the ray hits.
void render_radiance(__global const LENS_REAL* primitives, int n_primitives, __global const LENS_REAL* texels,
                     const LENS_REAL ray[4], LENS_REAL radiance[3]) {
  radiance[0] = radiance[1] = radiance[2] = LENS_LITERAL(0.0);
  const LENS_REAL dz = sqrt(fmax(LENS_LITERAL(1e-12), LENS_LITERAL(1.0) - ray[2] * ray[2] - ray[3] * ray[3]));
  const LENS_REAL tx = ray[2] / dz, ty = ray[3] / dz;
  for (int k = 0; k < n_primitives; ++k) {
    __global const LENS_REAL* p = primitives + RENDER_REALS * k;
    const int far = p[RENDER_FAR] != LENS_LITERAL(0.0);
    const LENS_REAL d = p[RENDER_DISTANCE];
    const LENS_REAL qx = (far ? -tx : ray[0] - d * tx) - p[RENDER_CENTRE];
    const LENS_REAL qy = (far ? -ty : ray[1] - d * ty) - p[RENDER_CENTRE + 1];
    if (p[RENDER_SHAPE] != LENS_LITERAL(0.0)) {
      if (qx * qx + qy * qy < p[RENDER_HALF] * p[RENDER_HALF]) {
        for (int c = 0; c < 3; ++c) radiance[c] = p[RENDER_RGB + c];
        return;
      }
      continue;
    }
    const LENS_REAL sx = qx / p[RENDER_HALF], sy = qy / p[RENDER_HALF + 1];
    if (p[RENDER_BOUNDED] != LENS_LITERAL(0.0) && !(fabs(sx) <= LENS_LITERAL(1.0) && fabs(sy) <= LENS_LITERAL(1.0)))
      continue;
    LENS_REAL f[3] = {LENS_LITERAL(1.0), LENS_LITERAL(1.0), LENS_LITERAL(1.0)};
    const int pattern = (int)p[RENDER_PATTERN];
    if (pattern == 1) {
      render_chart(sx, sy, f);
    } else if (pattern == 2) {
      // Nearest texel; s = (-1, +1) is the top left corner.
      const int w = (int)p[RENDER_TEX_SIZE], h = (int)p[RENDER_TEX_SIZE + 1];
      const int col = clamp((int)floor(LENS_LITERAL(0.5) * (sx + LENS_LITERAL(1.0)) * (LENS_REAL)w), 0, w - 1);
      const int row = clamp((int)floor(LENS_LITERAL(0.5) * (LENS_LITERAL(1.0) - sy) * (LENS_REAL)h), 0, h - 1);
      __global const LENS_REAL* t = texels + 3 * ((long)p[RENDER_TEXEL0] + (long)row * w + col);
      for (int c = 0; c < 3; ++c) f[c] = t[c];
    }
    for (int c = 0; c < 3; ++c) radiance[c] = f[c] * p[RENDER_RGB + c];
    return;
  }
}

// Pixels first_pixel .. first_pixel + n_pixels - 1 (row-major) of a width x height picture of
// the sensor (sensor_w x sensor_h mm): spp samples each, every one at `channels` wavelengths
// (3: R, G, B at lambda0..2; 1: lambda0 for all three). rgb gets the weighted radiance sums, 3
// per pixel, counts the samples with weight and their Newton steps, 2 per pixel.
__kernel void lens_render(__global const LENS_REAL* primitives, int n_primitives, __global const LENS_REAL* texels,
                          __global LENS_REAL* rgb, __global int* counts, int first_pixel, int n_pixels, int width,
                          int height, int spp, LENS_REAL sensor_w, LENS_REAL sensor_h, LENS_REAL stop_scale,
                          ulong seed, int channels, LENS_REAL lambda0, LENS_REAL lambda1, LENS_REAL lambda2,
                          int reverse) {
  const int i = get_global_id(0);
  if (i >= n_pixels) return;
  const int pixel = first_pixel + i;
  const LENS_REAL lambdas[3] = {lambda0, lambda1, lambda2};
  LENS_REAL sum[3] = {LENS_LITERAL(0.0), LENS_LITERAL(0.0), LENS_LITERAL(0.0)};
  int valid = 0, steps = 0;
  for (int s = 0; s < spp; ++s) {
    LENS_REAL sensor[2], stop[2];
    render_sample_point(seed, pixel, s, width, height, sensor_w, sensor_h, sensor, stop);
    for (int c = 0; c < channels; ++c) {
      LENS_REAL ray[4], weight;
      int iterations;
      if (lens_sample_aperture_status(sensor, stop, lambdas[c], stop_scale, ray, &weight, &iterations) != 0 ||
          !(weight > LENS_LITERAL(0.0)))
        continue;
      ++valid;
      steps += iterations;
      if (reverse) {
        // A reverse lens returns the sensor ray: its object side is the trace's output, the
        // direction turned into the forward sense.
        LENS_REAL in[5] = {ray[0], ray[1], ray[2], ray[3], lambdas[c]}, out[4], t;
        if (!lens_trace(in, out, &t)) continue;
        ray[0] = out[0];
        ray[1] = out[1];
        ray[2] = -out[2];
        ray[3] = -out[3];
      }
      LENS_REAL radiance[3];
      render_radiance(primitives, n_primitives, texels, ray, radiance);
      if (channels == 3)
        sum[c] += weight * radiance[c];
      else
        for (int k = 0; k < 3; ++k) sum[k] += weight * radiance[k];
    }
  }
  for (int k = 0; k < 3; ++k) rgb[3 * i + k] = sum[k];
  counts[2 * i] = valid;
  counts[2 * i + 1] = steps;
}

#ifdef LENS_SAMPLE_LANES
// lens_render on LENS_LANES pixels per work item (pixels first_pixel + LENS_LANES g + j), for a
// forward lens: each lane is a pixel, and the lanes draw the same samples in the same order as
// lens_render, so the sums are those of lens_render but for rounding. The sampler runs on
// vectors (lens_sample_aperture_lanes); the scene is shaded lane by lane.
__kernel void lens_render_lanes(__global const LENS_REAL* primitives, int n_primitives,
                                __global const LENS_REAL* texels, __global LENS_REAL* rgb, __global int* counts,
                                int first_pixel, int n_pixels, int width, int height, int spp, LENS_REAL sensor_w,
                                LENS_REAL sensor_h, LENS_REAL stop_scale, ulong seed, int channels,
                                LENS_REAL lambda0, LENS_REAL lambda1, LENS_REAL lambda2) {
  const int first = (int)get_global_id(0) * LENS_LANES;
  if (first >= n_pixels) return;
  const LENS_REAL lambdas[3] = {lambda0, lambda1, lambda2};
  LENS_REAL sum[3][LENS_LANES];
  int valid[LENS_LANES], steps[LENS_LANES];
  for (int j = 0; j < LENS_LANES; ++j) {
    sum[0][j] = sum[1][j] = sum[2][j] = LENS_LITERAL(0.0);
    valid[j] = steps[j] = 0;
  }
  for (int s = 0; s < spp; ++s) {
    LENS_REAL sx[LENS_LANES], sy[LENS_LANES], su[LENS_LANES], sv[LENS_LANES];
    for (int j = 0; j < LENS_LANES; ++j) {
      LENS_REAL sensor[2], stop[2];
      render_sample_point(seed, first_pixel + first + j, s, width, height, sensor_w, sensor_h, sensor, stop);
      sx[j] = sensor[0];
      sy[j] = sensor[1];
      // A lane past the last pixel asks for a point outside the stop: status 3, no work kept.
      su[j] = first + j < n_pixels ? stop[0] : LENS_LITERAL(2.0);
      sv[j] = stop[1];
    }
    const LENS_REALV sensor[2] = {LENS_CAT(vload, LENS_LANES)(0, sx), LENS_CAT(vload, LENS_LANES)(0, sy)};
    const LENS_REALV stop[2] = {LENS_CAT(vload, LENS_LANES)(0, su), LENS_CAT(vload, LENS_LANES)(0, sv)};
    for (int c = 0; c < channels; ++c) {
      LENS_REALV ray[4], weight, iterations;
      const LENS_REALV status =
          lens_sample_aperture_lanes(sensor, stop, (LENS_REALV)(lambdas[c]), stop_scale, ray, &weight, &iterations);
      LENS_REAL st[LENS_LANES], w[LENS_LANES], it[LENS_LANES], r[4][LENS_LANES];
      LENS_CAT(vstore, LENS_LANES)(status, 0, st);
      LENS_CAT(vstore, LENS_LANES)(weight, 0, w);
      LENS_CAT(vstore, LENS_LANES)(iterations, 0, it);
      for (int k = 0; k < 4; ++k) LENS_CAT(vstore, LENS_LANES)(ray[k], 0, r[k]);
      for (int j = 0; j < LENS_LANES; ++j) {
        if (st[j] != LENS_LITERAL(0.0) || !(w[j] > LENS_LITERAL(0.0))) continue;
        ++valid[j];
        steps[j] += (int)it[j];
        const LENS_REAL one_ray[4] = {r[0][j], r[1][j], r[2][j], r[3][j]};
        LENS_REAL radiance[3];
        render_radiance(primitives, n_primitives, texels, one_ray, radiance);
        if (channels == 3)
          sum[c][j] += w[j] * radiance[c];
        else
          for (int k = 0; k < 3; ++k) sum[k][j] += w[j] * radiance[k];
      }
    }
  }
  for (int j = 0; j < LENS_LANES && first + j < n_pixels; ++j) {
    for (int k = 0; k < 3; ++k) rgb[3 * (first + j) + k] = sum[k][j];
    counts[2 * (first + j)] = valid[j];
    counts[2 * (first + j) + 1] = steps[j];
  }
}
#endif
