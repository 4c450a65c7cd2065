// SCENE.json: planes with PNG textures and disc lights load into the flat scene; bad scenes are
// errors naming the file, the JSON pointer and the value; a textured plane renders upright, the
// same on the CPU and on the device.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "base/error.h"
#include "compile/compiler.h"
#include "compile/prescription.h"
#include "render/device_renderer.h"
#include "render/image.h"
#include "render/renderer.h"
#include "render/scene_file.h"

using namespace polyopt;
namespace fs = std::filesystem;

namespace {
/// A directory of its own, removed afterwards, holding quadrants.png: a 2 x 2 texture, top left
/// red, top right green, bottom left blue, bottom right white (linear 0.8 each).
struct SceneDir {
  fs::path dir;
  SceneDir() {
    dir = fs::temp_directory_path() / ("polyopt_scene_test_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    Image t;
    t.width = 2, t.height = 2;
    t.rgb = {0.8f, 0, 0, 0, 0.8f, 0, 0, 0, 0.8f, 0.8f, 0.8f, 0.8f};
    write_png(t, (dir / "quadrants.png").string());
    std::ofstream(dir / "not_a.png") << "hello";
  }
  ~SceneDir() { fs::remove_all(dir); }
  Scene parse(const std::string& text) const { return parse_scene_file(text, "s.json", dir.string()); }
};
const char* textured = R"({
  "planes": [{"distance_mm": 4000, "size_mm": [4000, 3000], "texture": "quadrants.png", "radiance": 2}],
  "lights": [{"distance_mm": 1500, "centre_mm": [-100, 50], "radius_mm": 8, "radiance": [9, 6, 3]}]
})";
}  // namespace

TEST_CASE("scene file: planes, textures and lights load, nearest first", "[render]") {
  const SceneDir d;
  const Scene s = d.parse(textured);
  REQUIRE(s.primitives.size() == 2);
  REQUIRE(s.textures.size() == 1);
  const ScenePrimitive& light = s.primitives[0];
  const ScenePrimitive& plane = s.primitives[1];
  CHECK(light.shape == ScenePrimitive::Shape::disc);
  CHECK(light.distance_mm == 1500);
  CHECK(light.centre == std::array<double, 2>{-100, 50});
  CHECK(light.half_size[0] == 8);
  CHECK(light.rgb == std::array<double, 3>{9, 6, 3});
  CHECK(plane.pattern == Pattern::texture);
  CHECK(plane.half_size == std::array<double, 2>{2000, 1500});
  CHECK(plane.rgb == std::array<double, 3>{2, 2, 2});
  const Texture& t = s.textures[0];
  CHECK(t.width == 2);
  CHECK(t.height == 2);
  // sRGB in 8 bits and back: within half a code step (0.8 linear is code 231, steps of ~0.007).
  const float expected[12] = {0.8f, 0, 0, 0, 0.8f, 0, 0, 0, 0.8f, 0.8f, 0.8f, 0.8f};
  for (int i = 0; i < 12; ++i) CHECK(std::abs(t.rgb[i] - expected[i]) < 0.004f);
}

TEST_CASE("scene file: bad scenes name the file, the field and the value", "[render]") {
  const SceneDir d;
  auto error_of = [&](const std::string& text) {
    try {
      d.parse(text);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string missing = (d.dir / "missing.png").string();
  CHECK(error_of(R"({"planes": [{"distance_mm": 10, "size_mm": [1, 1], "texture": "missing.png"}]})") ==
        "s.json: /planes/0/texture: cannot open '" + missing + "': No such file or directory");
  CHECK(error_of(R"({"planes": [{"distance_mm": 10, "size_mm": [1, -2], "radiance": 1}]})") ==
        "s.json: /planes/0/size_mm/1: must be > 0, got -2 mm");
  CHECK(error_of(R"({"planes": [{"distance_mm": 10, "sise_mm": [1, 1], "radiance": 1, "colour": 2}]})") ==
        "s.json: /planes/0: unknown keys 'sise_mm' (did you mean 'size_mm'?), 'colour'");
  CHECK(error_of(R"({"lights": [{"distance_mm": 10, "radius_mm": 1, "radiance": 1}], "plane": []})") ==
        "s.json: /: unknown key 'plane' (did you mean 'planes'?)");
  CHECK(error_of(R"({"lights": [{"distance_mm": -5, "radius_mm": 1, "radiance": 1}]})") ==
        "s.json: /lights/0/distance_mm: must be > 0, got -5 mm");
  CHECK(error_of(R"({"lights": [{"distance_mm": 5, "radius_mm": 1, "radiance": [1, -1, 0]}]})") ==
        "s.json: /lights/0/radiance: must be >= 0 (linear), got -1");
  CHECK(error_of(R"({"lights": [{"distance_mm": 5, "radius_mm": 1, "intensity": 3}]})") ==
        "s.json: /lights/0: a point light has an 'intensity' only; a disc light a 'radius_mm' and a 'radiance'");
  CHECK(error_of(R"({"lights": [{"distance_mm": 5}]})") ==
        "s.json: /lights/0: a light needs a 'radius_mm' and a 'radiance' (a disc) or an 'intensity' (a point)");
  const Scene with_point =
      d.parse(R"({"lights": [{"distance_mm": 900, "centre_mm": [1, 2], "intensity": [5, 4, 3]}]})");
  REQUIRE(with_point.primitives.size() == 1);
  CHECK(with_point.primitives[0].shape == ScenePrimitive::Shape::point);
  CHECK(with_point.primitives[0].rgb == std::array<double, 3>{5, 4, 3});
  CHECK(error_of(R"({"lights": [{"distance_mm": 5, "radius_mm": 1}]})") ==
        "s.json: /lights/0: missing required key 'radiance'");
  CHECK(error_of(R"({"planes": [{"distance_mm": 10, "size_mm": [1, 1]}]})") ==
        "s.json: /planes/0: a plane needs a 'texture' (PNG) or a 'radiance' (or both)");
  CHECK(error_of(R"({"planes": {}})") == "s.json: /planes: must be an array, got an object");
  CHECK(error_of(R"({})") == "s.json: /: the scene has no planes and no lights");
  CHECK(error_of(R"({"planes": [)").rfind("s.json: invalid JSON: ", 0) == 0);
  const std::string bad_png =
      error_of(R"({"planes": [{"distance_mm": 1, "size_mm": [1, 1], "texture": "not_a.png"}]})");
  CHECK(bad_png.rfind("s.json: /planes/0/texture: '" + (d.dir / "not_a.png").string() + "': not a readable PNG", 0) ==
        0);
  CHECK_THROWS_WITH(load_scene_file((d.dir / "nothing.json").string()),
                    Catch::Contains("nothing.json") && Catch::Contains("cannot open"));
}

TEST_CASE("scene file: a textured plane renders upright, the same on the CPU and the device", "[render][pocl]") {
  const SceneDir d;
  const Scene s = d.parse(R"({"planes": [{"distance_mm": 4000, "size_mm": [8000, 8000],
                                          "texture": "quadrants.png"}]})");
  const Lens lens = load_lens(std::string(POLYOPT_SOURCE_DIR) + "/lenses/cooke_triplet.json");
  const CompiledLens c = compile_lens(lens);
  RenderOptions o;
  o.width = 24;
  o.spp = 4;
  o.scene_file = &s;
  o.double_precision = true;
  const Image cpu = render(lens, c, o);
  OpenCLContext device("");
  const Image gpu = render_device(device, lens, c, o);
  CHECK(compare_images(cpu, gpu).psnr_db >= 100);
  // The picture's quadrants are the texture's: red top left, green top right, blue bottom left,
  // white bottom right (the plane is larger than the field, so its centre is the picture's).
  auto dominant = [&](int x, int y) {
    const float* p = gpu.at(x, y);
    if (p[0] > 0.1f && p[1] > 0.1f && p[2] > 0.1f) return 3;  // white
    return p[0] > 3 * std::max(p[1], p[2])   ? 0
           : p[1] > 3 * std::max(p[0], p[2]) ? 1
           : p[2] > 3 * std::max(p[0], p[1]) ? 2
                                             : -1;
  };
  CHECK(dominant(4, 3) == 0);
  CHECK(dominant(19, 3) == 1);
  CHECK(dominant(4, 12) == 2);
  CHECK(dominant(19, 12) == 3);
}
