// JsonFields and parse_json (src/base/json_fields.h): the messages name the file, the pointer and
// the value, for both nlohmann types the readers use.
#include "base/json_fields.h"

#include <catch2/catch.hpp>

#include <string>

using namespace polyopt;

namespace {
template <class Json>
std::string error_of(const std::string& text, const std::vector<std::string>& allowed) {
  try {
    const Json doc = parse_json<Json>(text, "f.json");
    const JsonFields<Json> f(doc, "f.json", "", allowed);
    if (f.has("size_mm")) (void)f.positive("size_mm");
    if (f.has("name")) (void)f.text("name");
    if (f.has("on")) (void)f.flag("on");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEMPLATE_TEST_CASE("JsonFields: unknown keys at once with their suggestions, then each value's type", "[json_fields]",
                   nlohmann::json, nlohmann::ordered_json) {
  const std::vector<std::string> allowed = {"size_mm", "name", "on", "colour"};
  CHECK(error_of<TestType>(R"({"size_mm": 2, "name": "a", "on": true})", allowed).empty());
  CHECK(error_of<TestType>(R"({"size": 2})", allowed) == "f.json: /: unknown key 'size' (did you mean 'size_mm'?)");
  CHECK(error_of<TestType>(R"({"color": 1, "zzz": 1})", allowed) ==
        "f.json: /: unknown keys 'color' (did you mean 'colour'?), 'zzz'");
  CHECK(error_of<TestType>(R"({"size_mm": -2.5})", allowed) == "f.json: /size_mm: must be > 0, got -2.5 mm");
  CHECK(error_of<TestType>(R"({"size_mm": "big"})", allowed) ==
        "f.json: /size_mm: must be a number, got string \"big\"");
  CHECK(error_of<TestType>(R"({"name": 3})", allowed) == "f.json: /name: must be a string, got 3");
  CHECK(error_of<TestType>(R"({"on": null})", allowed) == "f.json: /on: must be true or false, got null");
  CHECK(error_of<TestType>("[1]", allowed) == "f.json: /: must be an object, got an array");
}

TEST_CASE("parse_json: empty files, NaN and numbers beyond a double get their own words", "[json_fields]") {
  CHECK(error_of<nlohmann::json>("  \n", {}) == "f.json: invalid JSON: the file is empty");
  CHECK(error_of<nlohmann::json>(R"({"a": NaN})", {"a"}).find("NaN is not a JSON number") != std::string::npos);
  CHECK(error_of<nlohmann::ordered_json>("{\n  \"a\": 1e400}", {"a"}) ==
        "f.json: invalid JSON: line 2, column 8: number 1e400 is out of the range of a double (about 1.8e308)");
}
