// A rectangle of the canvas that shows a range of data: the map from data units to px, a frame
// with "nice" ticks (1, 2, 5 times a power of ten) labelled in physical units, and drawing in
// data units clipped to the rectangle, so nothing a plot draws leaves its panel.
#pragma once

#include <string>
#include <vector>

#include "plot/svg.h"

namespace polyopt::plot {

struct Range {
  double lo = 0, hi = 1;
  double span() const { return hi - lo; }
};

/// The range widened by `fraction` of its span on each side (a zero span becomes +-1 or +-|v|/10).
Range padded(Range r, double fraction);
/// Tick values covering [lo, hi], about `target` of them, at 1, 2 or 5 times a power of ten.
std::vector<double> nice_ticks(Range r, int target = 5);
/// A tick label: the shortest fixed form of `v` that tells adjacent ticks apart.
std::string tick_label(double v, double step);

class Axes {
 public:
  /// The panel at (left, top) of size w x h px showing x in `x` and y in `y` (y up).
  Axes(svg::Document& doc, double left, double top, double w, double h, Range x, Range y);
  /// Grows the x or the y range about its centre so that one data unit is as long in x as in y.
  void equal_aspect();

  double px(double x) const { return left_ + (x - x_.lo) / x_.span() * w_; }
  double py(double y) const { return top_ + h_ - (y - y_.lo) / y_.span() * h_; }
  svg::Point at(double x, double y) const { return {px(x), py(y)}; }
  Range x_range() const { return x_; }
  Range y_range() const { return y_; }
  bool inside(double x, double y) const;

  /// Frame, ticks, grid lines, and the axis labels (with their units) and the panel's title.
  void frame(const std::string& x_label, const std::string& y_label, const std::string& title);
  /// A polyline in data units, clipped to the panel; non-finite points break it.
  void polyline(const std::vector<std::array<double, 2>>& data, const svg::Style& style);
  void line(double x1, double y1, double x2, double y2, const svg::Style& style);
  /// A circle of radius `r_px` at a data point; nothing when the point is outside the panel.
  void dot(double x, double y, double r_px, const svg::Style& style);
  /// A circle whose radius is in data units (x scale), clipped by omission when it overflows.
  void circle(double x, double y, double r, const svg::Style& style);
  svg::Document& doc() { return doc_; }

 private:
  svg::Document& doc_;
  double left_, top_, w_, h_;
  Range x_, y_;
};

/// Stroke colours: the field points (axis, 70 %, full field), and a wavelength's hue.
const char* field_colour(int index);
std::string wavelength_colour(double lambda_nm);
/// A perceptually ordered colour ramp (dark blue -> green -> yellow) at t in [0, 1].
std::string ramp_colour(double t);

}  // namespace polyopt::plot
