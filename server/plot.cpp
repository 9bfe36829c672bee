#include "plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "bitmap_font.hpp"
#include "canvas.hpp"

namespace magalign {
namespace {

const Rgb kBackground = {1, 1, 1};
const Rgb kInk = {0.12f, 0.12f, 0.12f};
const Rgb kGrid = {0.88f, 0.88f, 0.88f};
constexpr std::size_t kMarkersUpTo = 40;

struct Tick {
  double at;  // in axis coordinates (log10 x on a log axis)
  std::string label;  // empty: a minor tick
};

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v == 0 ? 0.0 : v);  // no "-0"
  return buf;
}

// 1, 2 or 5 times a power of ten, about span / 6.
double nice_step(double span) {
  const double raw = span / 6, p = std::pow(10, std::floor(std::log10(raw))), f = raw / p;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

std::vector<Tick> linear_ticks(double lo, double hi) {
  const double step = nice_step(hi - lo);
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  std::vector<Tick> ticks;
  for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + 1e-9 * step; ++k) ticks.push_back({k * step, fixed(k * step, decimals)});
  return ticks;
}

// Decades labelled; 2 and 5 labelled too when the axis spans under two decades; the other
// integers as minor ticks.
std::vector<Tick> log_ticks(double lo, double hi) {
  std::vector<Tick> ticks;
  const bool few = hi - lo < 2;
  for (double e = std::floor(lo); e <= std::ceil(hi); ++e)
    for (int m = 1; m <= 9; ++m) {
      const double at = e + std::log10(m);
      if (at < lo - 1e-9 || at > hi + 1e-9) continue;
      const bool labelled = m == 1 || (few && (m == 2 || m == 5));
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", m * std::pow(10, e));
      ticks.push_back({at, labelled ? buf : ""});
    }
  return ticks;
}

// The segment clipped to the box (Liang-Barsky); false when nothing is left.
bool clip(double& x0, double& y0, double& x1, double& y1, double left, double top, double right, double bottom) {
  double t0 = 0, t1 = 1;
  const double dx = x1 - x0, dy = y1 - y0;
  const double p[4] = {-dx, dx, -dy, dy}, q[4] = {x0 - left, right - x0, y0 - top, bottom - y0};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double r = q[i] / p[i];
    if (p[i] < 0) t0 = std::max(t0, r);
    else t1 = std::min(t1, r);
    if (t0 > t1) return false;
  }
  const double ax = x0 + t0 * dx, ay = y0 + t0 * dy;
  x1 = x0 + t1 * dx, y1 = y0 + t1 * dy, x0 = ax, y0 = ay;
  return true;
}

}  // namespace

std::array<float, 3> plot_colour(std::size_t i) {
  static const std::array<Rgb, 8> palette = {{{0.000f, 0.447f, 0.698f},
                                              {0.835f, 0.369f, 0.000f},
                                              {0.000f, 0.620f, 0.451f},
                                              {0.800f, 0.475f, 0.655f},
                                              {0.902f, 0.624f, 0.000f},
                                              {0.337f, 0.706f, 0.914f},
                                              {0.000f, 0.000f, 0.000f},
                                              {0.941f, 0.894f, 0.259f}}};
  return palette[i % palette.size()];
}

double PlotArea::px(double x) const {
  const double u = log_x ? std::log10(x) : x;
  return left + (u - x_lo) / (x_hi - x_lo) * (right - left);
}
double PlotArea::py(double y) const { return bottom - (y - y_lo) / (y_hi - y_lo) * (bottom - top); }

Plot draw_plot(const std::vector<PlotSeries>& series, const PlotOptions& o) {
  for (const auto& [name, v] : {std::pair{"width", o.width}, std::pair{"height", o.height}})
    if (v < kMinPlotSide || v > kMaxPlotSide)
      throw std::invalid_argument(std::string("the plot's ") + name + " must be from " + std::to_string(kMinPlotSide) +
                                  " to " + std::to_string(kMaxPlotSide) + " pixels, got " + std::to_string(v));
  if (o.y_min && o.y_max && !(*o.y_min < *o.y_max))
    throw std::invalid_argument("the y range must have its minimum below its maximum");

  // The data's range.
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (const PlotSeries& s : series) {
    if (s.x.size() != s.y.size() || (!s.err.empty() && s.err.size() != s.y.size()))
      throw std::invalid_argument("curve \"" + s.label + "\": x, y and error arrays of different lengths");
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      if (o.log_x && !(s.x[i] > 0))
        throw std::invalid_argument("curve \"" + s.label + "\": x = " + fixed(s.x[i], 3) +
                                    " cannot be drawn on a logarithmic axis (x must be positive)");
      const double u = o.log_x ? std::log10(s.x[i]) : s.x[i];
      const double e = s.err.empty() || !std::isfinite(s.err[i]) ? 0 : std::abs(s.err[i]);
      x_lo = std::min(x_lo, u), x_hi = std::max(x_hi, u);
      y_lo = std::min(y_lo, s.y[i] - e), y_hi = std::max(y_hi, s.y[i] + e);
    }
  }
  if (!(x_lo <= x_hi)) throw std::invalid_argument("nothing to plot: no curve has a point with finite x and y");
  auto widen = [](double& lo, double& hi, double fraction) {
    const double span = hi > lo ? hi - lo : std::max(std::abs(lo), 1.0);
    lo -= fraction * span, hi += fraction * span;
  };
  widen(x_lo, x_hi, 0.03);
  if (o.y_min) y_lo = *o.y_min;
  if (o.y_max) y_hi = *o.y_max;
  if (!o.y_min || !o.y_max) {
    const double lo = y_lo, hi = y_hi;
    widen(y_lo, y_hi, 0.05);
    if (o.y_min) y_lo = *o.y_min;
    if (o.y_max) y_hi = *o.y_max;
    if (!(y_lo < y_hi)) y_lo = std::min(lo, y_hi) - 1, y_hi = std::max(hi, y_lo + 2);
  }
  const std::vector<Tick> xt = o.log_x ? log_ticks(x_lo, x_hi) : linear_ticks(x_lo, x_hi);
  const std::vector<Tick> yt = linear_ticks(y_lo, y_hi);

  // Layout: the title and the y label above the box, tick labels left of and under it,
  // the x label under those.
  const int s = std::clamp(static_cast<int>(std::lround(std::min(o.width, o.height) / 400.0)), 1, 8);
  const int line = text_line_height(s);
  int y_label_w = 0;
  for (const Tick& t : yt) y_label_w = std::max(y_label_w, text_width(t.label, s));
  PlotArea a;
  a.log_x = o.log_x;
  a.x_lo = x_lo, a.x_hi = x_hi, a.y_lo = y_lo, a.y_hi = y_hi;
  a.left = y_label_w + 14 * s;
  a.right = o.width - 16 * s;
  a.top = 8 * s + (o.title.empty() ? 0 : text_line_height(s + 1) + 4 * s) + (o.y_label.empty() ? 0 : line + 2 * s);
  a.bottom = o.height - 10 * s - line - (o.x_label.empty() ? 0 : line + 4 * s);

  Plot plot{Canvas::blank(o.width, o.height, kBackground), a};
  Canvas c{plot.image};
  const double axis_w = std::max(1, s / 2 + 1);
  auto outline = [&](double x0, double y0, double x1, double y1, double w) {
    c.line(x0, y0, x1, y0, w, kInk);
    c.line(x0, y1, x1, y1, w, kInk);
    c.line(x0, y0, x0, y1, w, kInk);
    c.line(x1, y0, x1, y1, w, kInk);
  };
  auto marked = [&](const PlotSeries& sr) { return o.markers.value_or(sr.x.size() <= kMarkersUpTo || !sr.err.empty()); };

  // Grid and ticks.
  for (const Tick& t : xt) {
    const double x = a.left + (t.at - x_lo) / (x_hi - x_lo) * (a.right - a.left);
    if (!t.label.empty()) c.line(x, a.top, x, a.bottom, 1, kGrid);
    c.line(x, a.bottom, x, a.bottom + (t.label.empty() ? 3 : 6) * s, axis_w, kInk);
    const int w = text_width(t.label, s);
    c.text(static_cast<int>(std::lround(x)) - w / 2, a.bottom + 9 * s, t.label, kInk, s);
  }
  for (const Tick& t : yt) {
    const double y = a.py(t.at);
    c.line(a.left, y, a.right, y, 1, kGrid);
    c.line(a.left - 6 * s, y, a.left, y, axis_w, kInk);
    const int w = text_width(t.label, s);
    c.text(a.left - 9 * s - w, static_cast<int>(std::lround(y - 3.5 * s)), t.label, kInk, s);
  }

  // Curves, then markers and error bars over them.
  const double box[4] = {double(a.left), double(a.top), double(a.right), double(a.bottom)};
  auto inside = [&](double x, double y) { return x >= box[0] && x <= box[2] && y >= box[1] && y <= box[3]; };
  for (std::size_t k = 0; k < series.size(); ++k) {
    const PlotSeries& sr = series[k];
    const Rgb colour = plot_colour(k);
    bool have_prev = false;
    double px0 = 0, py0 = 0;
    for (std::size_t i = 0; i < sr.x.size(); ++i) {
      if (!std::isfinite(sr.x[i]) || !std::isfinite(sr.y[i])) {
        have_prev = false;
        continue;
      }
      const double px = a.px(sr.x[i]), py = a.py(sr.y[i]);
      double x0 = px0, y0 = py0, x1 = px, y1 = py;
      if (have_prev && clip(x0, y0, x1, y1, box[0], box[1], box[2], box[3])) c.line(x0, y0, x1, y1, 1.5 * s + 0.5, colour);
      px0 = px, py0 = py, have_prev = true;
    }
    const bool marks = marked(sr);
    for (std::size_t i = 0; i < sr.x.size(); ++i) {
      if (!std::isfinite(sr.x[i]) || !std::isfinite(sr.y[i])) continue;
      const double px = a.px(sr.x[i]), py = a.py(sr.y[i]);
      if (!sr.err.empty() && std::isfinite(sr.err[i]) && sr.err[i] != 0) {
        double x0 = px, y0 = a.py(sr.y[i] - std::abs(sr.err[i])), x1 = px, y1 = a.py(sr.y[i] + std::abs(sr.err[i]));
        if (clip(x0, y0, x1, y1, box[0], box[1], box[2], box[3])) c.line(x0, y0, x1, y1, s, colour);
        for (double yc : {a.py(sr.y[i] - std::abs(sr.err[i])), a.py(sr.y[i] + std::abs(sr.err[i]))})
          if (inside(px, yc)) c.line(px - 4 * s, yc, px + 4 * s, yc, s, colour);
      }
      if (marks && inside(px, py)) c.disc(px, py, 3.5 * s, colour);
    }
  }

  // The box over the curves' ends, then labels and title.
  outline(a.left, a.top, a.right, a.bottom, axis_w);
  if (!o.title.empty()) c.text(a.left, 8 * s, o.title, kInk, s + 1);
  if (!o.y_label.empty()) c.text(std::max(2 * s, a.left - y_label_w - 9 * s), a.top - line - 2 * s, o.y_label, kInk, s);
  if (!o.x_label.empty())
    c.text((a.left + a.right) / 2 - text_width(o.x_label, s) / 2, o.height - 6 * s - line, o.x_label, kInk, s);

  // The legend, in the corner of the box with the fewest points under it.
  std::vector<std::size_t> shown;
  for (std::size_t k = 0; k < series.size(); ++k)
    if (!series[k].label.empty()) shown.push_back(k);
  if (!shown.empty()) {
    int label_w = 0;
    for (std::size_t k : shown) label_w = std::max(label_w, text_width(series[k].label, s));
    const int swatch = 20 * s, pad = 6 * s, row = line + 2 * s;
    const int w = pad * 3 + swatch + label_w, h = pad * 2 + row * static_cast<int>(shown.size()) - 2 * s;
    auto corner_x = [&](int corner) { return corner % 2 ? a.right - 8 * s - w : a.left + 8 * s; };
    auto corner_y = [&](int corner) { return corner / 2 ? a.bottom - 8 * s - h : a.top + 8 * s; };
    int best = 0;
    std::size_t best_count = std::numeric_limits<std::size_t>::max();
    for (int corner = 0; corner < 4; ++corner) {
      const int x0 = corner_x(corner), y0 = corner_y(corner);
      std::size_t count = 0;
      for (const PlotSeries& sr : series)
        for (std::size_t i = 0; i < sr.x.size(); ++i)
          if (std::isfinite(sr.x[i]) && std::isfinite(sr.y[i])) {
            const double px = a.px(sr.x[i]), py = a.py(sr.y[i]);
            count += px >= x0 && px <= x0 + w && py >= y0 && py <= y0 + h;
          }
      if (count < best_count) best_count = count, best = corner;
    }
    const int x0 = corner_x(best), y0 = corner_y(best);
    c.fill(x0, y0, x0 + w, y0 + h, kBackground);
    outline(x0, y0, x0 + w, y0 + h, 1);
    for (std::size_t r = 0; r < shown.size(); ++r) {
      const int y = y0 + pad + static_cast<int>(r) * row;
      const Rgb colour = plot_colour(shown[r]);
      const double mid = y + 3.5 * s;
      c.line(x0 + pad, mid, x0 + pad + swatch, mid, 1.5 * s + 0.5, colour);
      const PlotSeries& sr = series[shown[r]];
      if (marked(sr)) c.disc(x0 + pad + swatch / 2.0, mid, 3.5 * s, colour);
      c.text(x0 + 2 * pad + swatch, y, sr.label, kInk, s);
    }
  }
  return plot;
}

}  // namespace magalign
