// The OpenCL exact tracer (kernels/exact_tracer.cl) against the C++ exact tracer, ray for ray,
// and the OpenCL host layer. Device tests: tag [pocl] (they run on the PoCL CPU device).
//
// Tolerances: double: positions and directions 1e-9 mm, transmittance 1e-12, the same rays
// blocked with the same reasons at the same surfaces. float: positions 1e-3 mm, directions 1e-5,
// transmittance 1e-5, and at most 1% of the rays blocked differently (rays within float
// resolution of a rim or of the TIR limit may go either way).
#include "device/exact_device.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "base/error.h"
#include "optics/agf_catalog.h"
#include "optics/ghost.h"
#include "optics/tracer.h"
#include "../optics/surface_builder.h"

using namespace polyopt;
using namespace polyopt::test;

namespace {

// One context for the whole run, so that each kernel variant is built once.
OpenCLContext& device() {
  static const std::unique_ptr<OpenCLContext> context = std::make_unique<OpenCLContext>();
  return *context;
}

// An aperture stop, then a cemented doublet of spheres and a flat.
Lens doublet() {
  Lens lens;
  lens.name = "doublet";
  lens.surfaces = {as_stop(surface(0, 4, 7)),
                   surface(40, 6, 12, OpticalMaterial::from_abbe(1.5168, 64.17)),
                   surface(-30, 2, 12, OpticalMaterial::from_abbe(1.6727, 32.2)),
                   surface(-120, 3, 12),
                   surface(0, 2, 7.8, OpticalMaterial::constant(1.52)),
                   surface(0, 40, 7.6)};
  return lens;
}

// Conics, a conic with even-asphere terms, and an asphere on a flat base.
Lens aspheres() {
  Lens lens;
  lens.name = "aspheres";
  lens.surfaces = {with_conic(surface(25, 8, 12, OpticalMaterial::constant(1.7)), -0.8),
                   with_conic(surface(-60, 3, 12), 2.0, {2e-5, -3e-8, 1e-11}),
                   with_conic(surface(0, 2.5, 12, OpticalMaterial::from_abbe(1.5891, 61.2)), 0.0, {1e-4, -2e-7}),
                   with_conic(surface(-80, 35, 12), -1.5, {-4e-6, 0, 5e-12, 0, 0, 0, 0, 1e-24})};
  return lens;
}

// Crossed cylinders (one of them aspheric) between flats.
Lens cylinders() {
  Lens lens;
  lens.name = "cylinders";
  lens.surfaces = {
      with_profile(surface(30, 5, 15, OpticalMaterial::constant(1.6)), Profile::cylindrical_x), surface(0, 5, 15),
      with_profile(with_conic(surface(-40, 5, 15, OpticalMaterial::from_abbe(1.72, 29.5)), -0.5, {3e-6, 1e-9}),
                   Profile::cylindrical_y),
      surface(0, 40, 15)};
  return lens;
}

// A Cassegrain telescope: parabolic primary, hyperbolic (aspheric) secondary, a corrector plate.
// The thicknesses between the mirrors are negative.
Lens cassegrain() {
  Lens lens;
  lens.name = "cassegrain";
  lens.surfaces = {as_mirror(with_conic(surface(-400, -150, 50), -1.0)),
                   as_mirror(with_conic(surface(-150, 180, 20), -4.0, {1e-8})),
                   surface(0, 3, 20, OpticalMaterial::from_abbe(1.5168, 64.17)), surface(-500, 40, 20)};
  return lens;
}

// A half-ball: rays far enough from the axis meet the sphere beyond the critical angle. The
// rim of the sphere is wider than the rays that reach it, so TIR is the only reason there.
Lens half_ball() {
  Lens lens;
  lens.name = "half ball";
  lens.surfaces = {surface(0, 10, 30, OpticalMaterial::constant(1.5)), surface(-12, 20, 30)};
  return lens;
}

// A grid of rays over positions [-h, h]^2 and a few directions and wavelengths, plus rays that
// are invalid on input.
std::vector<RayIn> ray_grid(double h, double max_direction, int n = 9) {
  std::vector<RayIn> rays;
  const double lambdas[] = {486.1327, 587.5618, 656.2725};
  const double directions[][2] = {{0, 0}, {1, 0}, {0, -1}, {0.6, 0.8}, {-1, 1}};
  int which = 0;
  for (const auto& d : directions)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        RayIn ray;
        ray.x = h * (2.0 * i / (n - 1) - 1.0);
        ray.y = h * (2.0 * j / (n - 1) - 1.0);
        ray.dx = max_direction * d[0];
        ray.dy = max_direction * d[1];
        ray.lambda_nm = lambdas[which++ % 3];
        rays.push_back(ray);
      }
  RayIn bad;
  bad.dx = 0.8;
  bad.dy = 0.6;  // dx^2 + dy^2 = 1
  rays.push_back(bad);
  bad.dx = 0.9;
  rays.push_back(bad);
  bad = RayIn{};
  bad.y = NAN;
  rays.push_back(bad);
  bad = RayIn{};
  bad.lambda_nm = INFINITY;
  rays.push_back(bad);
  return rays;
}

struct Agreement {
  std::size_t rays = 0, valid = 0, mismatched_blocking = 0;
  double position = 0, direction = 0, transmittance = 0;  // largest differences
  std::vector<int> reasons = std::vector<int>(7, 0);      // device results by reason
};

Agreement compare(const Lens& lens, const std::vector<RayIn>& rays, const TraceOptions& options, bool use_float) {
  const auto device_results = trace_exact_device(device(), lens, rays, options, use_float);
  REQUIRE(device_results.size() == rays.size());
  Agreement a;
  a.rays = rays.size();
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const TraceResult expected = trace_exact(lens, rays[i], options);
    const TraceResult& got = device_results[i];
    ++a.reasons.at(static_cast<std::size_t>(got.reason));
    if (got.reason != expected.reason || got.surface != expected.surface) {
      ++a.mismatched_blocking;
      if (!use_float) {
        INFO(lens.name << " ray " << i << " (" << rays[i].x << ", " << rays[i].y << ", " << rays[i].dx << ", "
                       << rays[i].dy << ", " << rays[i].lambda_nm << " nm): C++ " << to_string(expected.reason)
                       << " at " << expected.surface << ", device " << to_string(got.reason) << " at " << got.surface);
        CHECK(got.reason == expected.reason);
        CHECK(got.surface == expected.surface);
      }
      continue;
    }
    if (!got.valid()) {
      // Blocked rays carry NaN, never a stale value.
      CHECK(std::isnan(got.x));
      CHECK(std::isnan(got.transmittance));
      continue;
    }
    ++a.valid;
    a.position = std::max({a.position, std::abs(got.x - expected.x), std::abs(got.y - expected.y)});
    a.direction = std::max({a.direction, std::abs(got.dx - expected.dx), std::abs(got.dy - expected.dy)});
    a.transmittance = std::max(a.transmittance, std::abs(got.transmittance - expected.transmittance));
  }
  return a;
}

void check_double(const Lens& lens, const std::vector<RayIn>& rays, const TraceOptions& options = {}) {
  const Agreement a = compare(lens, rays, options, false);
  INFO(lens.name << ": " << a.valid << " of " << a.rays << " rays valid; largest differences: position " << a.position
                 << " mm, direction " << a.direction << ", transmittance " << a.transmittance);
  CHECK(a.mismatched_blocking == 0);
  CHECK(a.position < 1e-9);
  CHECK(a.direction < 1e-9);
  CHECK(a.transmittance < 1e-12);
  // The grid must exercise the lens: most rays pass, and not all of them.
  CHECK(a.valid > a.rays / 4);
  CHECK(a.valid < a.rays);
}

void check_float(const Lens& lens, const std::vector<RayIn>& rays, const TraceOptions& options = {}) {
  const Agreement a = compare(lens, rays, options, true);
  INFO(lens.name << " (float): " << a.valid << " of " << a.rays << " rays valid, " << a.mismatched_blocking
                 << " blocked differently; largest differences: position " << a.position << " mm, direction "
                 << a.direction << ", transmittance " << a.transmittance);
  CHECK(a.mismatched_blocking <= a.rays / 100);
  CHECK(a.position < 1e-3);
  CHECK(a.direction < 1e-5);
  CHECK(a.transmittance < 1e-5);
  CHECK(a.valid > a.rays / 4);
}

}  // namespace

TEST_CASE("list_devices finds a device and the default context is PoCL's CPU", "[pocl]") {
  const auto all = list_devices();
  REQUIRE(!all.empty());
  for (const auto& info : all) INFO(info.to_string());
  const DeviceInfo& chosen = device().info();
  INFO(chosen.to_string());
  CHECK(!chosen.device_name.empty());
  const bool has_pocl_cpu = std::any_of(all.begin(), all.end(), [](const DeviceInfo& d) {
    return d.type == "CPU" && d.platform_name.find("Portable Computing Language") != std::string::npos;
  });
  if (has_pocl_cpu) {
    CHECK(chosen.type == "CPU");
    CHECK(chosen.platform_name.find("Portable Computing Language") != std::string::npos);
  }
}

TEST_CASE("device selectors: P:D indices, names, and unknown names", "[pocl]") {
  const DeviceInfo first = list_devices().front();
  OpenCLContext by_index(std::to_string(first.platform) + ":" + std::to_string(first.device));
  CHECK(by_index.info().device_name == first.device_name);
  OpenCLContext by_name(first.device_name.substr(0, 6));
  CHECK(by_name.info().device_name.find(first.device_name.substr(0, 6)) != std::string::npos);
  try {
    OpenCLContext none("no-such-device-anywhere");
    FAIL("an unknown selector must throw");
  } catch (const Error& e) {
    const std::string text = e.what();
    CHECK(text.find("no-such-device-anywhere") != std::string::npos);
    CHECK(text.find(first.device_name) != std::string::npos);  // the list of devices
  }
  CHECK_THROWS_AS(OpenCLContext("9:9"), Error);
}

TEST_CASE("a kernel that does not compile throws an Error with the build log", "[pocl]") {
  try {
    device().kernel("__kernel void broken(__global float* a) { a[0] = undeclared_thing; }", "", "broken");
    FAIL("the build must fail");
  } catch (const Error& e) {
    const std::string text = e.what();
    INFO(text);
    CHECK(text.find("clBuildProgram") != std::string::npos);
    CHECK(text.find("CL_BUILD_PROGRAM_FAILURE") != std::string::npos);
    CHECK(text.find("build log") != std::string::npos);
    CHECK(text.find("undeclared_thing") != std::string::npos);  // from the compiler's log
  }
}

TEST_CASE("programs are built once per source and options; a kernel runs and reads back", "[pocl]") {
  const std::string source =
      "__kernel void twice(__global const int* a, __global int* b, int n) {"
      "  int i = get_global_id(0); if (i < n) b[i] = 2 * a[i]; }";
  Kernel first = device().kernel(source, "", "twice");
  const std::size_t programs = device().programs_built();
  Kernel again = device().kernel(source, "", "twice");
  CHECK(device().programs_built() == programs);
  CHECK(again.build_ms() == 0.0);
  CHECK(first.build_ms() > 0.0);

  DeviceTimings timings;
  const std::vector<cl_int> input = {1, 2, 3, 40, -5};
  const DeviceBuffer a = device().upload(input, &timings);
  const DeviceBuffer b = device().create_buffer(input.size() * sizeof(cl_int));
  again.set_args(a, b, static_cast<cl_int>(input.size()));
  timings.kernel_ms += device().run(again, input.size());
  const auto output = device().read<cl_int>(b, input.size(), &timings);
  CHECK(output == std::vector<cl_int>({2, 4, 6, 80, -10}));
  CHECK(timings.kernel_ms >= 0.0);
  CHECK(timings.upload_ms >= 0.0);
  CHECK(timings.total_ms() > 0.0);
}

TEST_CASE("an output buffer is in memory and zero before a kernel writes part of it", "[pocl]") {
  // The kernel writes every other element; the ones it leaves are the fill's zeros, and the fill
  // is counted as a transfer, not as kernel time.
  Kernel odd = device().kernel("__kernel void odd(__global int* b) { int i = get_global_id(0); b[2 * i + 1] = i + 1; }",
                               "", "odd");
  DeviceTimings timings;
  const std::size_t n = 1 << 16;
  const DeviceBuffer b = device().create_output_buffer(2 * n * sizeof(cl_int), &timings);
  CHECK(timings.upload_ms > 0.0);
  odd.set_args(b);
  device().run(odd, n);
  const auto out = device().read<cl_int>(b, 2 * n);
  std::size_t wrong = 0;
  for (std::size_t i = 0; i < n; ++i) wrong += out[2 * i] != 0 || out[2 * i + 1] != static_cast<cl_int>(i + 1);
  CHECK(wrong == 0);
}

TEST_CASE("OpenCL errors name the call and the symbolic code", "[pocl]") {
  CHECK(std::string(cl_error_name(CL_BUILD_PROGRAM_FAILURE)) == "CL_BUILD_PROGRAM_FAILURE");
  try {
    check_cl(CL_INVALID_KERNEL_ARGS, "clEnqueueNDRangeKernel");
    FAIL("must throw");
  } catch (const Error& e) {
    CHECK(std::string(e.what()) == "opencl: clEnqueueNDRangeKernel: CL_INVALID_KERNEL_ARGS (-52)");
  }
  Kernel kernel = device().kernel("__kernel void one(__global int* a) { a[0] = 1; }", "", "one");
  CHECK_THROWS_WITH(device().run(kernel, 1), Catch::Contains("CL_INVALID_KERNEL_ARGS"));
  CHECK_THROWS_WITH(device().kernel("__kernel void one(__global int* a) { a[0] = 1; }", "", "two"),
                    Catch::Contains("CL_INVALID_KERNEL_NAME"));
}

TEST_CASE("a command that outlasts the timeout throws instead of hanging", "[pocl]") {
  OpenCLContext context;
  context.set_timeout(std::chrono::milliseconds(20));
  // About a second of work on one work item; the result is stored so it cannot be optimised away.
  Kernel kernel = context.kernel(
      "__kernel void spin(__global float* a, int n) { float x = a[0];"
      "  for (int i = 0; i < n; ++i) x = x * 0.999999f + 1e-7f; a[0] = x; }",
      "", "spin");
  const std::vector<float> input = {1.0f};
  const DeviceBuffer buffer = context.upload(input);
  kernel.set_args(buffer, static_cast<cl_int>(1000000000));
  CHECK_THROWS_WITH(context.run(kernel, 1), Catch::Contains("did not finish within 0.020 s"));
}

TEST_CASE("pack_surfaces lays out 41 reals per surface and rejects what the kernel cannot hold", "[pocl]") {
  const Lens lens = aspheres();
  const auto packed = pack_surfaces(lens);
  REQUIRE(packed.size() == lens.surfaces.size() * kDeviceSurfaceReals);
  const double* s1 = packed.data() + kDeviceSurfaceReals;
  CHECK(s1[0] == Approx(-1.0 / 60));
  CHECK(s1[1] == 2.0);
  CHECK(s1[2] == 3.0);
  CHECK(s1[3] == 12.0);
  CHECK(s1[7] == 3.0);
  CHECK(s1[8] == 2e-5);
  CHECK(s1[10] == 1e-11);
  CHECK(s1[11] == 0.0);
  CHECK(s1[16] == 0.0);  // air: constant
  CHECK(s1[17] == 1.0);
  CHECK(s1[18] == 1.0);
  const double* s0 = packed.data();
  CHECK(s0[16] == 0.0);
  CHECK(s0[18] == 1.7);
  CHECK(s0[40] == 0.0);  // no obscuration
  Lens obscured = lens;
  obscured.surfaces[1].obscuration = 2.5;
  CHECK(pack_surfaces(obscured)[kDeviceSurfaceReals + 40] == 2.5);

  Lens too_many = lens;
  too_many.surfaces[1].aspheric.assign(9, 0.0);
  CHECK_THROWS_WITH(pack_surfaces(too_many), Catch::Contains("surface 1") && Catch::Contains("9 aspheric"));
}

TEST_CASE("pack_coatings lays out each surface's layers and rejects more than the kernel holds", "[pocl]") {
  Lens lens = doublet();
  lens.surfaces[1].coating = Coating{{ThinFilmLayer{1.38, 99.6}, ThinFilmLayer{2.05, 67}}};
  const auto packed = pack_coatings(lens);
  REQUIRE(packed.size() == lens.surfaces.size() * kDeviceCoatingReals);
  const double* c1 = packed.data() + kDeviceCoatingReals;
  CHECK(c1[0] == 2.0);
  CHECK(c1[1] == 1.38);
  CHECK(c1[2] == 99.6);
  CHECK(c1[3] == 2.05);
  CHECK(packed[0] == 0.0);
  lens.surfaces[2].coating.layers.assign(17, ThinFilmLayer{1.5, 10});
  CHECK_THROWS_WITH(pack_coatings(lens), Catch::Contains("surface 2") && Catch::Contains("17 layers"));
}

TEST_CASE("pack_media lays out each medium's extinction table, none with absorption off", "[pocl]") {
  Lens lens = doublet();
  lens.surfaces[1].material = OpticalMaterial("N-BK7");
  const auto& table = lens.surfaces[1].material.extinction();
  REQUIRE(!table.empty());
  const auto packed = pack_media(lens);
  REQUIRE(packed.size() == lens.surfaces.size() * kDeviceMediumReals);
  const double* m1 = packed.data() + kDeviceMediumReals;
  CHECK(m1[0] == static_cast<double>(table.size()));
  CHECK(m1[1] == table[0].first);
  CHECK(m1[2] == table[0].second);
  CHECK(packed[0] == 0.0);  // the stop's air
  lens.absorption = false;
  CHECK(pack_media(lens)[kDeviceMediumReals] == 0.0);

  std::vector<std::pair<double, double>> long_table;
  for (int i = 0; i < 65; ++i) long_table.emplace_back(0.3 + 0.01 * i, 1e-8);
  lens.absorption = true;
  lens.surfaces[2].material =
      OpticalMaterial::catalogue_glass("TEST", "LONG", DispersionFormula::constant, {1.5}, 300, 2000, long_table);
  CHECK_THROWS_WITH(pack_media(lens), Catch::Contains("surface 2") && Catch::Contains("65 extinction entries"));
}

TEST_CASE("device exact tracer agrees with the C++ tracer in double", "[pocl]") {
  REQUIRE(device().info().fp64);
  SECTION("stop, spheres, flats, rims") { check_double(doublet(), ray_grid(8.5, 0.1)); }
  SECTION("conics and even aspheres") { check_double(aspheres(), ray_grid(13, 0.1)); }
  SECTION("cylindrical x and y") { check_double(cylinders(), ray_grid(16, 0.2)); }
  SECTION("the AGF formulas: Herzberger, Conrady, two resonances") {
    // The doublet's glasses replaced by AGF glasses of the three formulas the catalogue lacks.
    const auto glasses = parse_agf(
        "NM HZ 3 0 1.605212 40 0 0\nCD 1.585 0.006 0.0002 -0.002 1e-5 -1e-7\nLD 0.35 2.0\n"
        "NM CO 5 0 1.501498 60 0 0\nCD 1.49 0.006 0.0002\nLD 0.35 2.0\n"
        "NM HB 7 0 1.516429 60 0 0\nCD 2.27 0.011 0.012 0.01\nLD 0.35 2.0\n",
        "TEST", "test.agf");
    for (const OpticalMaterial& glass : glasses) {
      Lens lens = doublet();
      lens.name = glass.name();
      for (Surface& surface : lens.surfaces)
        if (!surface.material.is_air()) surface.material = glass;
      check_double(lens, ray_grid(8.5, 0.1));
    }
  }
  SECTION("absorbing glasses: exp(-alpha l) over each glass, and the glass before the image plane") {
    const OpticalMaterial glass =
        OpticalMaterial::catalogue_glass("TEST", "ABSORBER", DispersionFormula::constant, {1.58}, 300, 2000,
                                         {{0.45, 3e-6}, {0.55, 1.5e-6}, {0.65, 1e-6}});
    Lens lens = doublet();
    lens.name = "absorbing doublet";
    for (Surface& surface : lens.surfaces)
      if (!surface.material.is_air()) surface.material = glass;
    lens.surfaces.back().material = glass;
    check_double(lens, ray_grid(8.5, 0.1));
    check_float(lens, ray_grid(8.5, 0.1));
    // The absorption is there to be checked: off, the transmittances differ.
    Lens clear = lens;
    clear.absorption = false;
    const auto a = trace_exact_device(device(), lens, {RayIn{1, 1, 0, 0, 500}}, {});
    const auto b = trace_exact_device(device(), clear, {RayIn{1, 1, 0, 0, 500}}, {});
    CHECK(b[0].transmittance - a[0].transmittance > 0.1);
  }
  SECTION("coatings: one layer, a thin air gap in the cement, a stack") {
    Lens lens = doublet();
    lens.name = "coated doublet";
    lens.surfaces[1].coating = Coating{{ThinFilmLayer{kMgF2Index, 99.6}}};
    lens.surfaces[2].coating = Coating{{ThinFilmLayer{1.0, 150}}};  // 150 nm of air between the glasses
    lens.surfaces[3].coating = Coating{{ThinFilmLayer{1.38, 95}, ThinFilmLayer{2.05, 130}, ThinFilmLayer{1.62, 80}}};
    check_double(lens, ray_grid(8.5, 0.1));
    check_float(lens, ray_grid(8.5, 0.1));
  }
  SECTION("ghosts: two partial reflections, coated and not, through the unfolded lens") {
    Lens lens = doublet();
    lens.surfaces[3].coating = Coating{{ThinFilmLayer{kMgF2Index, 99.6}}};
    for (const GhostPath& path : ghost_paths(lens)) {
      const Lens ghost = ghost_lens(lens, path);
      const Agreement a = compare(ghost, ray_grid(6, 0.05), {}, false);
      INFO(ghost.name << ": " << a.valid << " of " << a.rays << " rays valid; position " << a.position
                      << " mm, transmittance " << a.transmittance);
      CHECK(a.mismatched_blocking == 0);
      CHECK(a.valid > 0);
      CHECK(a.position < 1e-9);
      CHECK(a.transmittance < 1e-12);
    }
  }
  SECTION("mirrors, negative thicknesses") { check_double(cassegrain(), ray_grid(52, 0.005)); }
  SECTION("central obscurations on the stop, a lens face and a mirror") {
    // The secondary of the Cassegrain shades the middle of its primary; the doublet gets discs
    // on its stop and on a face. Many rays of the grids meet a disc.
    Lens telescope = cassegrain();
    telescope.surfaces[0].obscuration = 20;
    Lens doublet_obscured = doublet();
    doublet_obscured.surfaces[0].obscuration = 2.5;
    doublet_obscured.surfaces[3].obscuration = 4;
    for (const Lens* lens : {&telescope, &doublet_obscured}) {
      const auto rays = ray_grid(lens == &telescope ? 52 : 8.5, lens == &telescope ? 0.005 : 0.1);
      check_double(*lens, rays);
      Lens clear = *lens;
      for (Surface& s : clear.surfaces) s.obscuration = 0;
      int obscured = 0;
      for (const RayIn& r : rays) obscured += !trace_exact(*lens, r).valid() && trace_exact(clear, r).valid();
      CAPTURE(lens->name, obscured, rays.size());
      CHECK(obscured > static_cast<int>(rays.size()) / 20);
      // Switching the rims off switches the discs off too.
      TraceOptions options;
      options.check_rims = false;
      CHECK(compare(*lens, rays, options, false).mismatched_blocking == 0);
    }
    check_float(doublet_obscured, ray_grid(8.5, 0.1));
  }
  SECTION("total internal reflection") { check_double(half_ball(), ray_grid(11, 0.05)); }
  SECTION("lambert and an explicit image distance") {
    TraceOptions options;
    options.lambert = true;
    options.image_distance_mm = 37.5;
    check_double(doublet(), ray_grid(8.5, 0.1), options);
  }
  SECTION("no rims") {
    TraceOptions options;
    options.check_rims = false;
    const Agreement a = compare(doublet(), ray_grid(8.5, 0.1), options, false);
    CHECK(a.mismatched_blocking == 0);
    CHECK(a.reasons[static_cast<int>(BlockReason::rim)] == 0);
    CHECK(a.reasons[static_cast<int>(BlockReason::stop)] == 0);
    CHECK(a.position < 1e-9);
  }
}

TEST_CASE("device exact tracer exercises every blocking reason", "[pocl]") {
  std::vector<int> reasons(7, 0);
  for (const Lens& lens : {doublet(), aspheres(), cylinders(), cassegrain(), half_ball()}) {
    const auto results = trace_exact_device(device(), lens, ray_grid(lens.name == "cassegrain" ? 52 : 14, 0.2), {});
    for (const auto& r : results) ++reasons.at(static_cast<std::size_t>(r.reason));
  }
  CHECK(reasons[static_cast<int>(BlockReason::none)] > 0);
  CHECK(reasons[static_cast<int>(BlockReason::total_internal_reflection)] > 0);
  CHECK(reasons[static_cast<int>(BlockReason::rim)] > 0);
  CHECK(reasons[static_cast<int>(BlockReason::stop)] > 0);
  CHECK(reasons[static_cast<int>(BlockReason::invalid_ray)] > 0);

  // A ray beyond a sphere's reach misses it; the asphere's Newton iteration fails off its domain.
  Lens ball = half_ball();
  ball.surfaces[1].semi_diameter = 100;
  RayIn far;
  far.y = 13;
  auto r = trace_exact_device(device(), ball, {far}, {});
  CHECK(r[0].reason == BlockReason::miss);
  CHECK(r[0].surface == 1);
  CHECK(trace_exact(ball, far).reason == BlockReason::miss);
  ball.surfaces[1].aspheric = {1e-6};
  r = trace_exact_device(device(), ball, {far}, {});
  CHECK(r[0].reason == BlockReason::newton);
  CHECK(trace_exact(ball, far).reason == BlockReason::newton);
}

TEST_CASE("the rim blocks a ray before it can be totally internally reflected", "[pocl]") {
  // At y = 10 the ray meets the R = -12 sphere beyond the critical angle and outside its 9 mm rim.
  Lens ball = half_ball();
  ball.surfaces[1].semi_diameter = 9;
  RayIn ray;
  ray.y = 10;
  const auto device_result = trace_exact_device(device(), ball, {ray}, {});
  CHECK(device_result[0].reason == BlockReason::rim);
  const TraceResult reference = trace_exact(ball, ray);
  INFO("C++ tracer: " << to_string(reference.reason));
  CHECK(reference.reason == BlockReason::rim);
}

TEST_CASE("the stop is tested on the plane at its vertex, even when it has a radius", "[pocl]") {
  // conventions.md: "The aperture stop is a plane at its vertex". On the plane this ray is at
  // y = 4.9 inside the 5 mm stop; on the R = 10 sphere it would be at y = 5.3, outside.
  Lens lens;
  lens.surfaces = {as_stop(surface(10, 5, 5)), surface(0, 10, 20)};
  RayIn ray;
  ray.y = 4.9;
  ray.dy = 0.3;
  const auto device_result = trace_exact_device(device(), lens, {ray}, {});
  CHECK(device_result[0].valid());
  CHECK(std::abs(device_result[0].y - (4.9 + 15 * 0.3 / std::sqrt(1 - 0.09))) < 1e-12);
  const TraceResult reference = trace_exact(lens, ray);
  INFO("C++ tracer: " << to_string(reference.reason));
  CHECK(reference.valid());
}

TEST_CASE("analytic checks of the device tracer", "[pocl]") {
  SECTION("a parabolic mirror focuses parallel rays exactly at R/2, also through Newton") {
    Lens lens;
    lens.surfaces = {as_mirror(with_conic(surface(-200, -100, 50), -1.0))};
    std::vector<RayIn> rays(3);
    rays[0].x = 30;
    rays[1].y = -45;
    rays[2].x = rays[2].y = 20;
    for (const bool newton : {false, true}) {
      if (newton) lens.surfaces[0].aspheric = {0.0};
      for (const auto& r : trace_exact_device(device(), lens, rays, {})) {
        REQUIRE(r.valid());
        CHECK(std::abs(r.x) < 1e-12);
        CHECK(std::abs(r.y) < 1e-12);
        CHECK(r.transmittance == 1.0);
      }
    }
  }
  SECTION("a tilted ray through a flat plate is displaced by t tan(theta')") {
    const double n = 1.5, t = 10, dx = 0.3;
    Lens lens;
    lens.surfaces = {surface(0, t, 20, OpticalMaterial::constant(n)), surface(0, 0, 20)};
    RayIn ray;
    ray.x = 1;
    ray.dx = dx;
    const auto r = trace_exact_device(device(), lens, {ray}, {})[0];
    const double inside = dx / n;
    CHECK(std::abs(r.x - (1 + t * inside / std::sqrt(1 - inside * inside))) < 1e-12);
    CHECK(std::abs(r.dx - dx) < 1e-15);
    // Normal incidence: two interfaces of T = 1 - ((n - 1) / (n + 1))^2 each.
    const double T1 = 1 - std::pow((n - 1) / (n + 1), 2);
    CHECK(std::abs(trace_exact_device(device(), lens, {RayIn{}}, {})[0].transmittance - T1 * T1) < 1e-15);
  }
}

TEST_CASE("device exact tracer in float agrees to 1e-3 mm", "[pocl]") {
  SECTION("doublet") { check_float(doublet(), ray_grid(8.5, 0.1)); }
  SECTION("aspheres") { check_float(aspheres(), ray_grid(13, 0.1)); }
  SECTION("cylinders") { check_float(cylinders(), ray_grid(16, 0.2)); }
  SECTION("cassegrain") { check_float(cassegrain(), ray_grid(52, 0.005)); }
  SECTION("half ball") { check_float(half_ball(), ray_grid(11, 0.05)); }
}

TEST_CASE("trace_exact_device reports build, transfer and kernel times", "[pocl]") {
  DeviceTimings timings;
  const auto rays = ray_grid(13, 0.15, 31);
  const auto results = trace_exact_device(device(), doublet(), rays, {}, false, &timings);
  CHECK(results.size() == rays.size());
  CHECK(timings.kernel_ms > 0.0);
  CHECK(timings.upload_ms >= 0.0);
  CHECK(timings.download_ms >= 0.0);
  CHECK(trace_exact_device(device(), doublet(), {}, {}).empty());
}
