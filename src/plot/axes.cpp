#include "plot/axes.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace polyopt::plot {

Range padded(Range r, double fraction) {
  if (!(r.span() > 0)) {
    const double half = r.lo == 0 ? 1.0 : std::abs(r.lo) / 10;
    return {r.lo - half, r.hi + half};
  }
  const double pad = fraction * r.span();
  return {r.lo - pad, r.hi + pad};
}

namespace {
double nice_step(double span, int target) {
  const double raw = span / std::max(1, target);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / power;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * power;
}
}  // namespace

std::vector<double> nice_ticks(Range r, int target) {
  std::vector<double> ticks;
  if (!(r.span() > 0) || !std::isfinite(r.span())) return ticks;
  const double step = nice_step(r.span(), target);
  for (double t = std::ceil(r.lo / step - 1e-9) * step; t <= r.hi + 1e-9 * step; t += step)
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  return ticks;
}

std::string tick_label(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  return fmt::format("{:.{}f}", v, std::min(decimals, 6));
}

Axes::Axes(svg::Document& doc, double left, double top, double w, double h, Range x, Range y)
    : doc_(doc), left_(left), top_(top), w_(w), h_(h), x_(x), y_(y) {}

void Axes::equal_aspect() {
  const double sx = x_.span() / w_, sy = y_.span() / h_;
  if (sx > sy) {
    const double c = (y_.lo + y_.hi) / 2, half = sx * h_ / 2;
    y_ = {c - half, c + half};
  } else {
    const double c = (x_.lo + x_.hi) / 2, half = sy * w_ / 2;
    x_ = {c - half, c + half};
  }
}

bool Axes::inside(double x, double y) const { return x >= x_.lo && x <= x_.hi && y >= y_.lo && y <= y_.hi; }

void Axes::frame(const std::string& x_label, const std::string& y_label, const std::string& title) {
  const svg::Style grid{"#e4e4e4", "none", 0.7};
  const svg::Style tick{"#444", "none", 1};
  const auto xt = nice_ticks(x_), yt = nice_ticks(y_);
  const double xs = xt.size() > 1 ? xt[1] - xt[0] : 1, ys = yt.size() > 1 ? yt[1] - yt[0] : 1;
  for (double t : xt) {
    doc_.line({px(t), top_}, {px(t), top_ + h_}, grid);
    doc_.line({px(t), top_ + h_}, {px(t), top_ + h_ + 4}, tick);
    doc_.text({px(t), top_ + h_ + 15}, tick_label(t, xs), {10, "middle"});
  }
  for (double t : yt) {
    doc_.line({left_, py(t)}, {left_ + w_, py(t)}, grid);
    doc_.line({left_ - 4, py(t)}, {left_, py(t)}, tick);
    doc_.text({left_ - 6, py(t) + 3.5}, tick_label(t, ys), {10, "end"});
  }
  doc_.rect({left_, top_}, w_, h_, {"#444", "none", 1});
  if (!x_label.empty()) doc_.text({left_ + w_ / 2, top_ + h_ + 31}, x_label, {11, "middle"});
  if (!y_label.empty()) doc_.text({left_ - 40, top_ + h_ / 2}, y_label, {11, "middle", "#222", false, -90});
  if (!title.empty()) doc_.text({left_ + w_ / 2, top_ - 7}, title, {12, "middle", "#222", true});
}

namespace {
/// Liang-Barsky: clips the segment a-b to the box; false when nothing of it is inside.
bool clip(std::array<double, 2>& a, std::array<double, 2>& b, Range x, Range y) {
  double t0 = 0, t1 = 1;
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {a[0] - x.lo, x.hi - a[0], a[1] - y.lo, y.hi - a[1]};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0)
      t0 = std::max(t0, t);
    else
      t1 = std::min(t1, t);
  }
  if (t0 > t1) return false;
  const std::array<double, 2> a0 = a;
  a = {a0[0] + t0 * dx, a0[1] + t0 * dy};
  b = {a0[0] + t1 * dx, a0[1] + t1 * dy};
  return true;
}
}  // namespace

void Axes::polyline(const std::vector<std::array<double, 2>>& data, const svg::Style& style) {
  std::vector<svg::Point> run;
  auto flush = [&] {
    doc_.polyline(run, style);
    run.clear();
  };
  for (std::size_t i = 1; i < data.size(); ++i) {
    std::array<double, 2> a = data[i - 1], b = data[i];
    if (!(std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(b[0]) && std::isfinite(b[1]))) {
      flush();
      continue;
    }
    const bool b_inside = inside(b[0], b[1]);
    if (!clip(a, b, x_, y_)) {
      flush();
      continue;
    }
    const svg::Point pa = at(a[0], a[1]);
    if (run.empty() || std::hypot(run.back()[0] - pa[0], run.back()[1] - pa[1]) > 1e-6) {
      flush();
      run.push_back(pa);
    }
    run.push_back(at(b[0], b[1]));
    if (!b_inside) flush();
  }
  flush();
}

void Axes::line(double x1, double y1, double x2, double y2, const svg::Style& style) {
  polyline({{x1, y1}, {x2, y2}}, style);
}

void Axes::dot(double x, double y, double r_px, const svg::Style& style) {
  if (!inside(x, y)) return;
  doc_.circle(at(x, y), r_px, style);
}

void Axes::circle(double x, double y, double r, const svg::Style& style) {
  const double r_px = r / x_.span() * w_;
  if (!inside(x - r, y - r) || !inside(x + r, y + r)) return;
  doc_.circle(at(x, y), r_px, style);
}

const char* field_colour(int index) {
  static const char* colours[] = {"#1f5fbf", "#2a9d3a", "#d2442f", "#8e44ad", "#e08a00"};
  return colours[index % 5];
}

std::string wavelength_colour(double lambda) {
  // Piecewise-linear hue of the visible spectrum, darkened to read on white.
  double r = 0, g = 0, b = 0;
  if (lambda < 490) {
    r = 0.2;
    g = 0.25 + (lambda - 400) / 90 * 0.4;
    b = 0.9;
  } else if (lambda < 560) {
    r = 0.1;
    g = 0.6;
    b = 0.9 - (lambda - 490) / 70 * 0.8;
  } else if (lambda < 600) {
    r = 0.1 + (lambda - 560) / 40 * 0.8;
    g = 0.6;
    b = 0.1;
  } else {
    r = 0.85;
    g = std::max(0.1, 0.6 - (lambda - 600) / 100 * 0.5);
    b = 0.1;
  }
  auto c = [](double v) { return static_cast<int>(std::lround(255 * std::clamp(v, 0.0, 1.0))); };
  return fmt::format("#{:02x}{:02x}{:02x}", c(r), c(g), c(b));
}

std::string ramp_colour(double t) {
  // Anchors from dark blue through teal and green to yellow.
  static const double anchors[5][3] = {
      {0.27, 0.00, 0.33}, {0.23, 0.32, 0.55}, {0.13, 0.57, 0.55}, {0.37, 0.79, 0.38}, {0.99, 0.91, 0.14}};
  t = std::isfinite(t) ? std::clamp(t, 0.0, 1.0) : 0.0;
  const double s = t * 4;
  const int i = std::min(3, static_cast<int>(s));
  const double f = s - i;
  auto c = [&](int k) {
    return static_cast<int>(std::lround(255 * (anchors[i][k] + f * (anchors[i + 1][k] - anchors[i][k]))));
  };
  return fmt::format("#{:02x}{:02x}{:02x}", c(0), c(1), c(2));
}

}  // namespace polyopt::plot
