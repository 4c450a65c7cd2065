// A small writer of self-contained SVG: a fixed canvas in px, the few primitives the plots need,
// no scripts, no external references, and only fonts every browser and rsvg have (Helvetica /
// Arial / sans-serif). Every coordinate is written with two decimals, so the text stays small.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace polyopt::svg {

using Point = std::array<double, 2>;  ///< canvas px, y down

struct Style {
  std::string stroke;
  std::string fill;
  double width;      ///< stroke width, px
  double opacity;    ///< of fill and stroke
  std::string dash;  ///< stroke-dasharray, e.g. "4 3"; empty = solid
  Style(std::string stroke_ = "none", std::string fill_ = "none", double width_ = 1.0, double opacity_ = 1.0,
        std::string dash_ = "")
      : stroke(std::move(stroke_)), fill(std::move(fill_)), width(width_), opacity(opacity_), dash(std::move(dash_)) {}
};

struct TextStyle {
  double size;         ///< px
  std::string anchor;  ///< start | middle | end
  std::string colour;
  bool bold;
  double rotate;  ///< degrees about the anchor point
  TextStyle(double size_ = 12, std::string anchor_ = "start", std::string colour_ = "#222", bool bold_ = false,
            double rotate_ = 0)
      : size(size_), anchor(std::move(anchor_)), colour(std::move(colour_)), bold(bold_), rotate(rotate_) {}
};

/// Escapes &, <, >, " for XML text and attribute values.
std::string escape(const std::string& text);

class Document {
 public:
  Document(double width, double height);
  double width() const { return width_; }
  double height() const { return height_; }

  void line(Point a, Point b, const Style& style);
  void polyline(const std::vector<Point>& points, const Style& style);
  void polygon(const std::vector<Point>& points, const Style& style);
  void circle(Point centre, double radius, const Style& style);
  void rect(Point corner, double w, double h, const Style& style);
  void text(Point anchor, const std::string& text, const TextStyle& style = {});
  /// A <title> tooltip for the whole drawing (what it shows).
  void title(const std::string& text);

  /// The document with its XML declaration (an .svg file).
  std::string file() const;
  /// The <svg> element alone, to inline in HTML.
  std::string element() const;

 private:
  double width_, height_;
  std::string title_, body_;
};

}  // namespace polyopt::svg
