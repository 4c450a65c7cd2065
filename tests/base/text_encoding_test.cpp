// decode_text (src/base/text_encoding.h): the encodings lens files and glass catalogues come in.
#include "base/text_encoding.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <string>

using namespace polyopt;

TEST_CASE("decode_text: UTF-16 LE with a mark, UTF-8, ISO-8859-1", "[text]") {
  // "Ø18" in each encoding.
  CHECK(decode_text(std::string("\xFF\xFE\xD8\x00"
                                "1\x00"
                                "8\x00",
                                8)) ==
        "\xC3\x98"
        "18");
  CHECK(decode_text("\xC3\x98"
                    "18") ==
        "\xC3\x98"
        "18");
  CHECK(decode_text("\xEF\xBB\xBF"
                    "\xC3\x98"
                    "18") ==
        "\xC3\x98"
        "18");
  CHECK(decode_text("\xD8"
                    "18") ==
        "\xC3\x98"
        "18");
  // A UTF-8 mark before bytes that are not UTF-8 (found by fuzz_import): ISO-8859-1 after all.
  CHECK(decode_text("\xEF\xBB\xBF"
                    "\xD8\xFF") == "\xC3\x98\xC3\xBF");
  // Byte runs of UTF-8's shape that RFC 3629 excludes (found by fuzz_import: a lead byte F6, above
  // U+10FFFF), an overlong form and a surrogate: ISO-8859-1, and what comes out is UTF-8 that a
  // JSON writer takes.
  for (const std::string bad : {"A\xF6\xBE\xAC\xAF", "\xC0\xAF", "\xED\xA0\x80", "\xF4\x90\x80\x80"}) {
    const std::string text = decode_text(bad);
    std::size_t high = 0;
    for (const char ch : bad) high += static_cast<unsigned char>(ch) >= 0x80;
    CHECK(text.size() == bad.size() + high);  // every byte above 0x7F as two
    CHECK_NOTHROW(nlohmann::json(text).dump());
  }
  // The largest code point and the last before the surrogates stay as they are.
  CHECK(decode_text("\xF4\x8F\xBF\xBF") == "\xF4\x8F\xBF\xBF");
  CHECK(decode_text("\xED\x9F\xBF") == "\xED\x9F\xBF");
  // A surrogate pair: U+1F50D.
  CHECK(decode_text(std::string("\xFF\xFE\x3D\xD8\x0D\xDD", 6)) == "\xF0\x9F\x94\x8D");
}

TEST_CASE("split_lines: lines without their line ends, numbered as the file's", "[text_encoding]") {
  using polyopt::split_lines;
  CHECK(split_lines("").empty());
  CHECK(split_lines("a\nb") == std::vector<std::string>{"a", "b"});
  CHECK(split_lines("a\r\nb\r\n") == std::vector<std::string>{"a", "b"});
  CHECK(split_lines("\n\nc\n") == std::vector<std::string>{"", "", "c"});
  CHECK(split_lines("x\r") == std::vector<std::string>{"x"});
}
