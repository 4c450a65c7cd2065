// Reading JSON documents with errors that say where and what: the file, the JSON pointer of the
// value and what is wrong with it ("lens.json: /surfaces/3/radius: must be a number, got string
// \"flat\""), unknown keys reported all at once with a did-you-mean. The lens prescriptions and the
// render scene files read their objects through JsonFields; each picks its nlohmann type (scene
// files keep their keys in file order for the messages).
#pragma once

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "base/error.h"

namespace polyopt {

/// The unit of a key's value, for messages: " mm" for lengths (a key ending in _mm, or one of
/// the prescription's radius, thickness, semi_diameter, obscuration), " nm" for wavelengths.
std::string json_unit_of(const std::string& key);

/// " (did you mean ...?)" for an unknown key: the key with its unit suffix ('height' ->
/// 'height_mm'), which edit distance alone misses, else the nearest allowed keys; "" if none.
std::string suggest_json_key(const std::string& key, const std::vector<std::string>& allowed);

/// The message of a document nlohmann could not parse: its own (line and column), naming NaN and
/// infinities as what JSON does not have; `byte` is where the parser stopped.
std::string json_parse_error_text(const std::string& text, std::size_t byte, const std::string& what);

/// The message of a number beyond the range of a double ("1e400"), with its line and column.
std::string json_range_error_text(const std::string& text, const std::string& what);

/// A value as a message shows it: `string "x"`, `boolean true`, `null`, `an array`, a number.
template <class Json>
std::string describe_json(const Json& v) {
  switch (v.type()) {
    case Json::value_t::string: return "string " + v.dump();
    case Json::value_t::boolean: return std::string("boolean ") + (v.template get<bool>() ? "true" : "false");
    case Json::value_t::null: return "null";
    case Json::value_t::array: return "an array";
    case Json::value_t::object: return "an object";
    default: return v.dump();
  }
}

/// `text` as a JSON document; Error(where, "invalid JSON: ...") if it is not one.
template <class Json>
Json parse_json(const std::string& text, const std::string& where) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) throw Error(where, "invalid JSON: the file is empty");
  try {
    return Json::parse(text);
  } catch (const typename Json::parse_error& e) {
    throw Error(where, "invalid JSON: " + json_parse_error_text(text, e.byte, e.what()));
  } catch (const typename Json::out_of_range& e) {
    throw Error(where, "invalid JSON: " + json_range_error_text(text, e.what()));
  }
}

/// One JSON object's fields, at `pointer` in the file `where`. Making it checks that the value
/// is an object and reports its unknown keys, all at once; the getters check each value's type.
template <class Json>
class JsonFields {
 public:
  JsonFields(const Json& object, std::string where, std::string pointer, const std::vector<std::string>& allowed)
      : object_(object), where_(std::move(where)), pointer_(std::move(pointer)) {
    if (!object_.is_object()) fail(self(), "must be an object, got " + describe_json(object_));
    std::string unknown;
    int count = 0;
    for (auto it = object_.begin(); it != object_.end(); ++it)
      if (std::find(allowed.begin(), allowed.end(), it.key()) == allowed.end())
        unknown += (count++ ? ", '" : "'") + it.key() + "'" + suggest_json_key(it.key(), allowed);
    if (count) fail(self(), (count == 1 ? "unknown key " : "unknown keys ") + unknown);
  }

  /// The object's own pointer ("/" for the document) and a key's.
  std::string self() const { return pointer_.empty() ? "/" : pointer_; }
  std::string at(const std::string& key) const { return pointer_ + "/" + key; }
  bool has(const std::string& key) const { return object_.contains(key); }
  void require(const std::string& key) const {
    if (!has(key)) fail(self(), "missing required key '" + key + "'");
  }
  const Json& get(const std::string& key) const {
    require(key);
    return object_.at(key);
  }
  [[noreturn]] void fail(const std::string& pointer, const std::string& what) const {
    throw Error(where_ + ": " + pointer, what);
  }

  /// `v` (at `pointer`) as a finite number.
  double number_value(const Json& v, const std::string& pointer) const {
    if (!v.is_number()) fail(pointer, "must be a number, got " + describe_json(v));
    const double d = v.template get<double>();
    if (!std::isfinite(d)) fail(pointer, fmt::format("must be finite, got {}", d));
    return d;
  }
  double number(const std::string& key) const { return number_value(get(key), at(key)); }
  double number_or(const std::string& key, double fallback) const { return has(key) ? number(key) : fallback; }
  double positive(const std::string& key) const {
    const double d = number(key);
    if (!(d > 0)) fail(at(key), fmt::format("must be > 0, got {}{}", d, json_unit_of(key)));
    return d;
  }
  std::string text(const std::string& key) const {
    const Json& v = get(key);
    if (!v.is_string()) fail(at(key), "must be a string, got " + describe_json(v));
    return v.template get<std::string>();
  }
  bool flag(const std::string& key) const {
    if (!has(key)) return false;
    const Json& v = get(key);
    if (!v.is_boolean()) fail(at(key), "must be true or false, got " + describe_json(v));
    return v.template get<bool>();
  }

 private:
  const Json& object_;
  std::string where_, pointer_;
};

}  // namespace polyopt
