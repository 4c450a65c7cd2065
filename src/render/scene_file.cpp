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
#include "base/suggest.h"
#include "render/image.h"

namespace polyopt {
namespace {

using json = nlohmann::ordered_json;  // keys in file order, for the messages

std::string describe(const json& v) {
  if (v.is_string()) return "\"" + v.get<std::string>() + "\"";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return v.dump();
}

/// "Did you mean" for an unknown key: the key with its unit suffix ('radius' -> 'radius_mm'),
/// which edit distance alone misses, else the nearest allowed keys.
std::string suggest_key(const std::string& key, const std::vector<std::string>& allowed) {
  if (std::find(allowed.begin(), allowed.end(), key + "_mm") != allowed.end())
    return " (did you mean '" + key + "_mm'?)";
  return did_you_mean(key, allowed, 2);
}

/// One object's fields; unknown keys are reported, all at once, when it is made.
class Fields {
 public:
  Fields(const json& object, std::string where, std::string pointer, std::vector<std::string> allowed)
      : object_(object), where_(std::move(where)), pointer_(std::move(pointer)) {
    if (!object_.is_object()) fail(self(), "must be an object, got " + describe(object_));
    std::string unknown;
    int count = 0;
    for (auto it = object_.begin(); it != object_.end(); ++it)
      if (std::find(allowed.begin(), allowed.end(), it.key()) == allowed.end()) {
        unknown += (count++ ? ", '" : "'") + it.key() + "'" + suggest_key(it.key(), allowed);
      }
    if (count) fail(self(), (count == 1 ? "unknown key " : "unknown keys ") + unknown);
  }
  std::string self() const { return pointer_.empty() ? "/" : pointer_; }
  std::string at(const std::string& key) const { return pointer_ + "/" + key; }
  bool has(const std::string& key) const { return object_.contains(key); }
  const json& get(const std::string& key) const {
    if (!has(key)) fail(self(), "missing required key '" + key + "'");
    return object_.at(key);
  }
  [[noreturn]] void fail(const std::string& pointer, const std::string& what) const {
    throw Error(where_ + ": " + pointer, what);
  }
  double number(const json& v, const std::string& pointer) const {
    if (!v.is_number()) fail(pointer, "must be a number, got " + describe(v));
    return v.get<double>();
  }
  double positive(const std::string& key) const {
    const double d = number(get(key), at(key));
    if (!(d > 0)) fail(at(key), fmt::format("must be > 0, got {} mm", d));
    return d;
  }
  /// [a, b] of numbers; `positive` = each > 0.
  std::array<double, 2> pair(const std::string& key, bool positive) const {
    const json& v = get(key);
    if (!v.is_array() || v.size() != 2) fail(at(key), "must be an array of two numbers, got " + describe(v));
    std::array<double, 2> out{};
    for (std::size_t i = 0; i < 2; ++i) {
      out[i] = number(v[i], at(key) + "/" + std::to_string(i));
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
      for (std::size_t i = 0; i < 3; ++i) out[i] = number(v[i], at(key) + "/" + std::to_string(i));
    } else {
      fail(at(key), "must be a number or an array [r, g, b], got " + describe(v));
    }
    for (double c : out)
      if (!(c >= 0)) fail(at(key), fmt::format("must be >= 0 (linear), got {}", c));
    return out;
  }
  std::string text(const std::string& key) const {
    const json& v = get(key);
    if (!v.is_string()) fail(at(key), "must be a string (a PNG file), got " + describe(v));
    return v.get<std::string>();
  }

 private:
  const json& object_;
  std::string where_, pointer_;
};

}  // namespace

bool is_scene_file(const std::string& name) {
  return name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0;
}

Scene parse_scene_file(const std::string& text, const std::string& where, const std::string& directory) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {
    std::string what = e.what();
    const auto bracket = what.find("] ");
    if (bracket != std::string::npos) what = what.substr(bracket + 2);
    throw Error(where, "invalid JSON: " + what);
  }
  const Fields top(doc, where, "", {"planes", "lights"});
  Scene scene;
  std::map<std::string, int> texture_of;  // a file used by several planes is read once
  auto list = [&](const std::string& key) -> const json& {
    static const json empty = json::array();
    if (!top.has(key)) return empty;
    const json& v = top.get(key);
    if (!v.is_array()) top.fail("/" + key, "must be an array, got " + describe(v));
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
