#include "render/renderer.h"

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <vector>

#include "base/error.h"
#include "base/numbers.h"
#include "base/parallel.h"
#include "compile/sampling.h"
#include "render/flare.h"
#include "render/sample_rng.h"

namespace polyopt {

RenderPlan plan_render(const Lens& lens, const CompiledLens& compiled, const RenderOptions& o) {
  if (o.width < 1 || o.width > 16384) throw Error("--width", fmt::format("{} is not in 1..16384", o.width));
  if (o.height < 0 || o.height > 16384) throw Error("--height", fmt::format("{} is not in 1..16384", o.height));
  if (o.spp < 1 || o.spp > 1 << 20) throw Error("--spp", fmt::format("{} is not in 1..1048576", o.spp));
  RenderPlan plan;
  plan.width = o.width;
  plan.height =
      o.height > 0 ? o.height
                   : std::max(1, static_cast<int>(std::lround(o.width * lens.sensor_height_mm / lens.sensor_width_mm)));
  plan.sensor_width_mm = lens.sensor_width_mm;
  plan.sensor_height_mm = lens.sensor_height_mm;
  if (o.scene_file) {
    plan.scene = *o.scene_file;
  } else {
    const double efl = std::abs(compiled.paraxial.x.efl);
    plan.scene = builtin_scene(o.scene, lens.object_at_infinity ? kInfinity : lens.object_distance_mm,
                               0.5 * lens.sensor_width_mm / efl, efl);
  }
  sort_near_to_far(plan.scene);
  const bool spectral = compiled.num_vars == 5;
  plan.channels = spectral ? 3 : 1;
  plan.lambda_nm[0] = spectral ? 610.0 : compiled.wavelength_nm;
  plan.lambda_nm[1] = compiled.wavelength_nm;
  plan.lambda_nm[2] = spectral ? 465.0 : compiled.wavelength_nm;
  const double n_eff = compiled.paraxial.y.f_number / o.stop_scale;
  plan.norm = std::isfinite(n_eff) && n_eff > 0 ? 4 * n_eff * n_eff / M_PI : 1;
  return plan;
}

void add_point_lights(Image& image, const RenderPlan& plan, const Lens& lens, const CompiledLens& compiled,
                      const RenderOptions& o) {
  std::vector<const ScenePrimitive*> lights;
  for (const ScenePrimitive& p : plan.scene.primitives)
    if (p.shape == ScenePrimitive::Shape::point) lights.push_back(&p);
  if (lights.empty()) return;
  if (compiled.reverse && !o.exact)
    throw Error("--scene",
                "point lights are light-traced from the object side: they need a forward compile "
                "(without --reverse), or --exact");
  std::unique_ptr<ApertureSampler> poly;
  std::unique_ptr<ExactApertureSampler> exact;
  if (o.exact)
    exact = std::make_unique<ExactApertureSampler>(lens, compiled);
  else
    poly = std::make_unique<ApertureSampler>(compiled);
  const int n = 256 * o.spp;
  const unsigned threads = o.threads > 0 ? static_cast<unsigned>(o.threads) : hardware_threads();
  struct Splat {
    int x = -1, y = -1;     ///< the pixel; x = -1: the sample adds nothing
    double irradiance = 0;  ///< times the light's colour
  };
  const double pixel_area = plan.sensor_width_mm / plan.width * plan.sensor_height_mm / plan.height;
  for (std::size_t k = 0; k < lights.size(); ++k) {
    const ScenePrimitive& light = *lights[k];
    // Its own stream: the "pixel" index past every pixel of the picture.
    const std::uint64_t stream = (std::uint64_t{1} << 48) + k;
    for (int c = 0; c < plan.channels; ++c) {
      // The light samples on all threads (each independent: the generator is counter-based),
      // then splatted in sample order, so the picture does not depend on the threads.
      std::vector<Splat> splats(static_cast<std::size_t>(n));
      parallel_chunks(splats.size(), threads, 64, 256, [&](std::size_t begin, std::size_t end) {
        for (std::size_t s = begin; s < end; ++s) {
          const std::uint64_t index = s * static_cast<std::uint64_t>(plan.channels) + static_cast<std::uint64_t>(c);
          const double r = std::sqrt(sample_uniform(o.seed, stream, index, 2));
          const double phi = 2 * M_PI * sample_uniform(o.seed, stream, index, 3);
          const double uv[2] = {r * std::cos(phi), r * std::sin(phi)};
          const double at[2] = {light.centre[0], light.centre[1]};
          const LightSample l = exact ? exact->trace_light(at, light.distance_mm, uv, plan.lambda_nm[c], o.stop_scale)
                                      : poly->trace_light(at, light.distance_mm, uv, plan.lambda_nm[c], o.stop_scale);
          if (!l.valid || !(l.weight > 0)) continue;
          // Hidden by a plane or disc between the light and the lens.
          const ScenePrimitive* hit = plan.scene.first_hit(l.ray[0], l.ray[1], l.ray[2], l.ray[3]);
          if (hit && hit->distance_mm < light.distance_mm) continue;
          // The pixel it lands in: pixel_sample's mapping inverted (the picture is upright).
          const double px = (0.5 - l.sensor[0] / plan.sensor_width_mm) * plan.width;
          const double py = (0.5 + l.sensor[1] / plan.sensor_height_mm) * plan.height;
          if (!(px >= 0 && px < plan.width && py >= 0 && py < plan.height)) continue;
          splats[s] = {static_cast<int>(px), static_cast<int>(py), l.weight / n / pixel_area * plan.norm};
        }
      });
      for (const Splat& splat : splats) {
        if (splat.x < 0) continue;
        float* pixel = image.at(splat.x, splat.y);
        for (int ch = 0; ch < 3; ++ch)
          if (plan.channels == 1 || ch == c) pixel[ch] += static_cast<float>(splat.irradiance * light.rgb[ch]);
      }
    }
  }
}

Image render(const Lens& lens, const CompiledLens& compiled, const RenderOptions& o, RenderStats* stats,
             const std::function<void(double)>& progress) {
  const RenderPlan plan = plan_render(lens, compiled, o);
  const auto start = std::chrono::steady_clock::now();
  const ApertureSampler poly(compiled);
  std::unique_ptr<ExactApertureSampler> exact;
  if (o.exact) exact = std::make_unique<ExactApertureSampler>(lens, compiled);

  Image image;
  image.width = plan.width;
  image.height = plan.height;
  image.rgb.assign(3 * static_cast<std::size_t>(image.width) * image.height, 0.f);
  const Scene& scene = plan.scene;
  const bool spectral = plan.channels == 3;
  const double* lambdas = plan.lambda_nm;
  const double norm = plan.norm;

  const ExactReference ref = exact_reference(lens, compiled);
  std::atomic<int> next_row{0}, rows_done{0};
  std::atomic<std::size_t> samples{0}, valid{0}, iterations{0};
  std::mutex progress_mutex;
  auto work = [&] {
    for (int y; (y = next_row++) < image.height;) {
      std::size_t row_samples = 0, row_valid = 0, row_iterations = 0;
      for (int x = 0; x < image.width; ++x) {
        double sum[3] = {0, 0, 0};
        for (int s = 0; s < o.spp; ++s) {
          // Counter-based: the picture does not depend on the threads, and poly, exact and device
          // renders with one seed draw the same points.
          const PixelSample ps =
              pixel_sample(o.seed, x, y, s, image.width, image.height, plan.sensor_width_mm, plan.sensor_height_mm);
          const double* sensor = ps.sensor;
          const double* uv = ps.stop;
          for (int c = 0; c < (spectral ? 3 : 1); ++c) {
            const ApertureSample a = exact ? exact->sample(sensor, uv, lambdas[c], o.stop_scale)
                                           : poly.sample(sensor, uv, lambdas[c], o.stop_scale);
            ++row_samples;
            if (!a.valid || !(a.weight > 0)) continue;
            ++row_valid;
            row_iterations += a.iterations;
            // The object-side ray: a reverse lens returns the sensor ray; its
            // object side is the trace's output, direction reversed into the
            // forward sense (docs/conventions.md).
            std::array<double, 4> ray = a.ray;
            if (compiled.reverse) {
              if (exact) {
                // ExactApertureSampler returns the sensor ray too: trace it
                // through the reversed lens.
                const TraceResult t =
                    trace_exact(ref.lens, RayIn{ray[0], ray[1], ray[2], ray[3], lambdas[c]}, ref.options);
                if (!t.valid()) continue;
                ray = {t.x, t.y, -t.dx, -t.dy};
              } else {
                const TraceResult t = evaluate_compiled(compiled, RayIn{ray[0], ray[1], ray[2], ray[3], lambdas[c]});
                if (!t.valid()) continue;
                ray = {t.x, t.y, -t.dx, -t.dy};
              }
            }
            const auto radiance = scene.radiance(ray[0], ray[1], ray[2], ray[3]);
            if (spectral)
              sum[c] += a.weight * radiance[c];
            else
              for (int k = 0; k < 3; ++k) sum[k] += a.weight * radiance[k];
          }
        }
        float* px = image.at(x, y);
        for (int k = 0; k < 3; ++k) px[k] = static_cast<float>(sum[k] / o.spp * norm);
      }
      samples += row_samples, valid += row_valid, iterations += row_iterations;
      const int done = ++rows_done;
      if (progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress(static_cast<double>(done) / image.height);
      }
    }
  };
  const int threads = o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  add_point_lights(image, plan, lens, compiled, o);
  add_ghosts(image, plan, lens, compiled, o);
  if (stats) {
    stats->samples = samples;
    stats->valid = valid;
    stats->mean_iterations = valid ? static_cast<double>(iterations) / valid : 0;
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return image;
}

}  // namespace polyopt
