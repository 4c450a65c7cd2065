#include "render/scene_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "base/error.h"
#include "base/json_fields.h"
#include "render/image.h"

namespace polyopt {
namespace {

using json = nlohmann::ordered_json;  // keys in file order, for the messages

/// One object's fields (base/json_fields.h), with the scene's pairs and colours.
class Fields : public JsonFields<json> {
 public:
  using JsonFields::JsonFields;
  /// [a, b] of numbers; `positive` = each > 0.
  std::array<double, 2> pair(const std::string& key, bool positive) const {
    const json& v = get(key);
    if (!v.is_array() || v.size() != 2) fail(at(key), "must be an array of two numbers, got " + describe_json(v));
    std::array<double, 2> out{};
    for (std::size_t i = 0; i < 2; ++i) {
      out[i] = number_value(v[i], at(key) + "/" + std::to_string(i));
      if (positive && !(out[i] > 0))
        fail(at(key) + "/" + std::to_string(i), fmt::format("must be > 0, got {} mm", out[i]));
    }
    return out;
  }
  /// A number (grey) or [r, g, b], each >= 0 and finite.
  std::array<double, 3> radiance(const std::string& key, double fallback) const {
    if (!has(key)) return {fallback, fallback, fallback};
    const json& v = get(key);
    std::array<double, 3> out{};
    if (v.is_number()) {
      out.fill(v.get<double>());
    } else if (v.is_array() && v.size() == 3) {
      for (std::size_t i = 0; i < 3; ++i) out[i] = number_value(v[i], at(key) + "/" + std::to_string(i));
    } else {
      fail(at(key), "must be a number or an array [r, g, b], got " + describe_json(v));
    }
    for (double c : out)
      if (!(c >= 0)) fail(at(key), fmt::format("must be >= 0 (linear), got {}", c));
    return out;
  }
};

}  // namespace

bool is_scene_file(const std::string& name) {
  return name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0;
}

Scene parse_scene_file(const std::string& text, const std::string& where, const std::string& directory) {
  const json doc = parse_json<json>(text, where);
  const Fields top(doc, where, "", {"planes", "lights"});
  Scene scene;
  std::map<std::string, int> texture_of;  // a file used by several planes is read once
  auto list = [&](const std::string& key) -> const json& {
    static const json empty = json::array();
    if (!top.has(key)) return empty;
    const json& v = top.get(key);
    if (!v.is_array()) top.fail("/" + key, "must be an array, got " + describe_json(v));
    return v;
  };
  for (std::size_t i = 0; i < list("planes").size(); ++i) {
    const std::string pointer = "/planes/" + std::to_string(i);
    const Fields f(list("planes")[i], where, pointer, {"distance_mm", "centre_mm", "size_mm", "texture", "radiance"});
    ScenePrimitive p;
    p.distance_mm = f.positive("distance_mm");
    p.centre = f.has("centre_mm") ? f.pair("centre_mm", false) : std::array<double, 2>{0, 0};
    const std::array<double, 2> size = f.pair("size_mm", true);
    p.half_size = {0.5 * size[0], 0.5 * size[1]};
    if (!f.has("texture") && !f.has("radiance"))
      f.fail(pointer, "a plane needs a 'texture' (PNG) or a 'radiance' (or both)");
    p.rgb = f.radiance("radiance", 1);
    if (f.has("texture")) {
      const std::string name = f.text("texture");
      const std::string path = (std::filesystem::path(directory) / name).string();
      auto it = texture_of.find(path);
      if (it == texture_of.end()) {
        std::ifstream in(path, std::ios::binary);
        if (!in) f.fail(f.at("texture"), fmt::format("cannot open '{}': {}", path, std::strerror(errno)));
        std::ostringstream bytes;
        bytes << in.rdbuf();
        const Image image = read_png(bytes.str(), where + ": " + f.at("texture") + ": '" + path + "'");
        Texture t;
        t.width = image.width;
        t.height = image.height;
        t.rgb = image.rgb;
        t.source = path;
        scene.textures.push_back(std::move(t));
        it = texture_of.emplace(path, static_cast<int>(scene.textures.size()) - 1).first;
      }
      p.pattern = Pattern::texture;
      p.texture = it->second;
    }
    scene.primitives.push_back(p);
  }
  for (std::size_t i = 0; i < list("lights").size(); ++i) {
    const std::string pointer = "/lights/" + std::to_string(i);
    const Fields f(list("lights")[i], where, pointer,
                   {"distance_mm", "centre_mm", "radius_mm", "radiance", "intensity"});
    ScenePrimitive p;
    p.distance_mm = f.positive("distance_mm");
    p.centre = f.has("centre_mm") ? f.pair("centre_mm", false) : std::array<double, 2>{0, 0};
    // A disc has a radius and a radiance, a point an intensity.
    if (f.has("intensity")) {
      if (f.has("radius_mm") || f.has("radiance"))
        f.fail(pointer, "a point light has an 'intensity' only; a disc light a 'radius_mm' and a 'radiance'");
      p.shape = ScenePrimitive::Shape::point;
      p.rgb = f.radiance("intensity", 1);
    } else {
      if (!f.has("radius_mm") && !f.has("radiance"))
        f.fail(pointer, "a light needs a 'radius_mm' and a 'radiance' (a disc) or an 'intensity' (a point)");
      p.shape = ScenePrimitive::Shape::disc;
      const double radius = f.positive("radius_mm");
      p.half_size = {radius, radius};
      if (!f.has("radiance")) f.fail(pointer, "missing required key 'radiance'");
      p.rgb = f.radiance("radiance", 1);
    }
    scene.primitives.push_back(p);
  }
  if (scene.primitives.empty()) top.fail("/", "the scene has no planes and no lights");
  sort_near_to_far(scene);
  return scene;
}

Scene load_scene_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  return parse_scene_file(text.str(), path, std::filesystem::path(path).parent_path().string());
}

}  // namespace polyopt
