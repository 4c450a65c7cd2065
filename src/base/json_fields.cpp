#include "base/json_fields.h"

#include <fmt/format.h>

#include <cctype>

#include "base/suggest.h"

namespace polyopt {
namespace {

/// Line and column (from 1) of byte `offset` of `text`.
std::string line_column(const std::string& text, std::size_t offset) {
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return fmt::format("line {}, column {}", line, column);
}

/// The word of `text` that ends at byte `end` (exclusive), for naming a bad literal.
std::string word_before(const std::string& text, std::size_t end) {
  end = std::min(end, text.size());
  std::size_t begin = end;
  while (begin > 0 && (std::isalnum(static_cast<unsigned char>(text[begin - 1])) || text[begin - 1] == '-' ||
                       text[begin - 1] == '+' || text[begin - 1] == '.'))
    --begin;
  std::size_t stop = end;
  while (stop < text.size() && std::isalnum(static_cast<unsigned char>(text[stop]))) ++stop;
  return text.substr(begin, stop - begin);
}

}  // namespace

std::string json_unit_of(const std::string& key) {
  auto ends_with = [&](const char* suffix) {
    const std::string s = suffix;
    return key.size() >= s.size() && key.compare(key.size() - s.size(), s.size(), s) == 0;
  };
  if (ends_with("_mm") || key == "radius" || key == "thickness" || key == "semi_diameter" || key == "obscuration")
    return " mm";
  if (ends_with("_nm")) return " nm";
  return "";
}

std::string suggest_json_key(const std::string& key, const std::vector<std::string>& allowed) {
  for (const char* suffix : {"_mm", "_nm"})
    if (std::find(allowed.begin(), allowed.end(), key + suffix) != allowed.end())
      return " (did you mean '" + key + suffix + "'?)";
  return did_you_mean(key, allowed, 2);
}

std::string json_parse_error_text(const std::string& text, std::size_t byte, const std::string& what) {
  // nlohmann's message carries the line and column; keep it, without the exception id.
  std::string message = what;
  const auto colon = message.find("] ");
  if (colon != std::string::npos) message = message.substr(colon + 2);
  // NaN and infinities are not JSON; say so rather than only "invalid literal".
  const std::string word = word_before(text, byte);
  for (const char* literal : {"NaN", "nan", "Infinity", "-Infinity", "+Infinity", "inf", "-inf"})
    if (word == literal) message += "; " + word + " is not a JSON number (JSON has no NaN or infinities)";
  return message;
}

std::string json_range_error_text(const std::string& text, const std::string& what) {
  // nlohmann names the token ("1e400") but not where it is.
  std::string token = what;
  const auto quote = token.find('\'');
  token = quote == std::string::npos ? "" : token.substr(quote + 1, token.rfind('\'') - quote - 1);
  const auto at = token.empty() ? std::string::npos : text.find(token);
  return (at == std::string::npos ? std::string() : line_column(text, at) + ": ") + "number " + token +
         " is out of the range of a double (about 1.8e308)";
}

}  // namespace polyopt
