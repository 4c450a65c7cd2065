// Text files in the encodings other programs write them in, read as UTF-8.
#pragma once

#include <string>
#include <vector>

namespace polyopt {

/// The text of a file in UTF-8: UTF-16 LE with a byte-order mark and UTF-8 (with or without a
/// mark) are decoded as such, anything else that is not valid UTF-8 is read as ISO-8859-1 (the
/// three encodings Zemax lens files and AGF glass catalogues come in).
std::string decode_text(const std::string& bytes);

/// The lines of a text, without their line ends ("\n" or "\r\n"); line k of the file is
/// element k - 1. A final line end starts no further line.
std::vector<std::string> split_lines(const std::string& text);

/// The words of a line: its runs of characters other than white space.
std::vector<std::string> split_words(const std::string& line);

}  // namespace polyopt
