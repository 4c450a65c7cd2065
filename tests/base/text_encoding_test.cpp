// decode_text (src/base/text_encoding.h): the encodings lens files and glass catalogues come in.
#include "base/text_encoding.h"

#include <catch2/catch.hpp>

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
