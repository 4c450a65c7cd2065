#include "compile/ray_csv.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "base/error.h"

namespace polyopt {
namespace {

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    fields.push_back(trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return fields;
}

// A row is five numbers; a line this long is not a ray file. The bound keeps memory flat even
// for a huge file with no newline in it.
constexpr std::size_t kMaxLineBytes = 65536;

// std::getline with a bound: false at the end of the input; throws "file:line: ..." on a line
// longer than kMaxLineBytes.
bool read_line(std::istream& in, std::string& line, const std::string& where, long line_number) {
  line.clear();
  const std::istream::sentry ok(in, true);
  if (!ok) return false;
  std::streambuf* buf = in.rdbuf();
  while (true) {
    const int c = buf->sbumpc();
    if (c == std::char_traits<char>::eof()) {
      in.setstate(std::ios::eofbit);
      return !line.empty();
    }
    if (c == '\n') return true;
    if (line.size() == kMaxLineBytes)
      throw Error(where + ":" + std::to_string(line_number),
                  fmt::format("line longer than {} bytes: not a ray file", kMaxLineBytes));
    line.push_back(static_cast<char>(c));
  }
}

}  // namespace

RayCsvReader::RayCsvReader(std::istream& in, std::string where, double default_lambda_nm)
    : in_(in), where_(std::move(where)), default_lambda_(default_lambda_nm) {
  std::string header;
  if (!read_line(in_, header, where_, 1))
    throw Error(where_ + ":1", "empty file: expected the header x,y,dx,dy[,lambda_nm]");
  line_ = 1;
  if (header.size() >= 3 && header.compare(0, 3, "\xEF\xBB\xBF") == 0) header = header.substr(3);
  const auto fields = split(header);
  const std::vector<std::string> base = {"x", "y", "dx", "dy"};
  bool ok = fields.size() == 4 || fields.size() == 5;
  for (std::size_t i = 0; ok && i < 4; ++i) ok = fields[i] == base[i];
  if (ok && fields.size() == 5) ok = fields[4] == "lambda_nm";
  if (!ok) throw Error(where_ + ":1", "bad header '" + trim(header) + "': expected x,y,dx,dy or x,y,dx,dy,lambda_nm");
  has_lambda_ = fields.size() == 5;
}

bool RayCsvReader::next(RayIn& ray) {
  std::string line;
  while (read_line(in_, line, where_, line_ + 1)) {
    ++line_;
    if (trim(line).empty()) continue;
    const auto fields = split(line);
    const std::size_t expected = has_lambda_ ? 5 : 4;
    const std::string where = where_ + ":" + std::to_string(line_);
    if (fields.size() != expected)
      throw Error(where, fmt::format("expected {} fields ({}), got {}", expected,
                                     has_lambda_ ? "x,y,dx,dy,lambda_nm" : "x,y,dx,dy", fields.size()));
    double v[5] = {0, 0, 0, 0, default_lambda_};
    static const char* names[5] = {"x", "y", "dx", "dy", "lambda_nm"};
    for (std::size_t i = 0; i < expected; ++i) {
      // std::from_chars, not strtod: a ray file reads the same under every locale (strtod takes
      // "1,5" for 1.5 under a German one).
      const std::string& f = fields[i];
      const char* begin = f.data() + (!f.empty() && f[0] == '+' ? 1 : 0);
      const char* last = f.data() + f.size();
      const auto [end, ec] = std::from_chars(begin, last, v[i]);
      if (f.empty() || end != last || (ec != std::errc() && ec != std::errc::result_out_of_range))
        throw Error(where, fmt::format("{}: not a number: '{}'", names[i], f));
      if (ec == std::errc::result_out_of_range) {
        // Underflow (1e-400) is a number too small to matter; overflow is an error.
        const auto e = f.find_first_of("eE");
        if (e == std::string::npos || e + 1 >= f.size() || f[e + 1] != '-')
          throw Error(where, fmt::format("{}: {} is out of the range of a double (about 1.8e308)", names[i], f));
        v[i] = 0;
      }
      if (!std::isfinite(v[i])) throw Error(where, fmt::format("{}: must be finite, got {}", names[i], fields[i]));
    }
    const double s = v[2] * v[2] + v[3] * v[3];
    if (!(s < 1.0))
      throw Error(where, fmt::format("direction cosines dx = {}, dy = {} have dx^2 + dy^2 = {:.6g}, which must be < 1",
                                     fields[2], fields[3], s));
    if (!(v[4] > 0)) {
      if (has_lambda_) throw Error(where, fmt::format("lambda_nm: must be > 0, got {}", fields[4]));
      throw Error(where, fmt::format("no lambda_nm column, and the default wavelength {} nm is not > 0: "
                                     "add a lambda_nm column",
                                     default_lambda_));
    }
    ray = {v[0], v[1], v[2], v[3], v[4]};
    return true;
  }
  if (in_.bad()) throw Error(where_, "read failed");
  return false;
}

void write_result_header(std::ostream& out) { out << "x,y,dx,dy,transmittance,valid\n"; }

void write_result_row(std::ostream& out, const TraceResult& r) {
  if (!r.valid()) {
    out << "nan,nan,nan,nan,nan,0\n";
    return;
  }
  out << fmt::format("{},{},{},{},{},1\n", r.x, r.y, r.dx, r.dy, r.transmittance);
}

}  // namespace polyopt
