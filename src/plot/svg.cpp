#include "plot/svg.h"

#include <fmt/format.h>

#include <algorithm>

namespace polyopt::svg {
namespace {

std::string style_attributes(const Style& s) {
  // No stroke is SVG's default; no fill is not (black is), so it is always written.
  std::string a = fmt::format(R"( fill="{}")", s.fill);
  if (s.stroke != "none") a += fmt::format(R"( stroke="{}" stroke-width="{:.2f}")", s.stroke, s.width);
  if (s.opacity != 1.0) a += fmt::format(R"( opacity="{:.3f}")", s.opacity);
  if (!s.dash.empty()) a += fmt::format(R"( stroke-dasharray="{}")", s.dash);
  return a;
}

std::string points_attribute(const std::vector<Point>& points) {
  std::string p;
  for (const Point& q : points) p += fmt::format("{}{:.2f},{:.2f}", p.empty() ? "" : " ", q[0], q[1]);
  return p;
}

}  // namespace

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  return out;
}

Document::Document(double width, double height) : width_(width), height_(height) {}

void Document::line(Point a, Point b, const Style& style) {
  body_ += fmt::format(R"(<line x1="{:.2f}" y1="{:.2f}" x2="{:.2f}" y2="{:.2f}"{}/>)", a[0], a[1], b[0], b[1],
                       style_attributes(style)) +
           "\n";
}

void Document::polyline(const std::vector<Point>& points, const Style& style) {
  if (points.size() < 2) return;
  body_ += fmt::format(R"(<polyline points="{}"{}/>)", points_attribute(points), style_attributes(style)) + "\n";
}

void Document::polygon(const std::vector<Point>& points, const Style& style) {
  if (points.size() < 3) return;
  body_ += fmt::format(R"(<polygon points="{}"{}/>)", points_attribute(points), style_attributes(style)) + "\n";
}

void Document::circle(Point c, double r, const Style& style) {
  body_ +=
      fmt::format(R"(<circle cx="{:.2f}" cy="{:.2f}" r="{:.2f}"{}/>)", c[0], c[1], r, style_attributes(style)) + "\n";
}

void Document::rect(Point corner, double w, double h, const Style& style) {
  body_ += fmt::format(R"(<rect x="{:.2f}" y="{:.2f}" width="{:.2f}" height="{:.2f}"{}/>)", corner[0], corner[1],
                       std::max(0.0, w), std::max(0.0, h), style_attributes(style)) +
           "\n";
}

void Document::text(Point a, const std::string& text, const TextStyle& s) {
  std::string attributes = fmt::format(R"(x="{:.2f}" y="{:.2f}" font-size="{:.1f}" text-anchor="{}" fill="{}")", a[0],
                                       a[1], s.size, s.anchor, s.colour);
  if (s.bold) attributes += R"( font-weight="bold")";
  if (s.rotate != 0) attributes += fmt::format(R"a( transform="rotate({:.1f} {:.2f} {:.2f})")a", s.rotate, a[0], a[1]);
  body_ += "<text " + attributes + ">" + escape(text) + "</text>\n";
}

void Document::title(const std::string& text) { title_ = text; }

std::string Document::element() const {
  std::string s = fmt::format(
      R"(<svg xmlns="http://www.w3.org/2000/svg" width="{0:.0f}" height="{1:.0f}" viewBox="0 0 {0:.0f} {1:.0f}" )"
      R"(font-family="Helvetica, Arial, sans-serif">)",
      width_, height_);
  s += "\n";
  if (!title_.empty()) s += "<title>" + escape(title_) + "</title>\n";
  s += fmt::format(R"(<rect x="0" y="0" width="{:.0f}" height="{:.0f}" fill="#ffffff"/>)", width_, height_) + "\n";
  return s + body_ + "</svg>\n";
}

std::string Document::file() const { return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" + element(); }

}  // namespace polyopt::svg
