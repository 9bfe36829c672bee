#include "pole_figure.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <set>
#include <stdexcept>

#include "bitmap_font.hpp"
#include "canvas.hpp"
#include "colour_map.hpp"
#include "plot.hpp"

namespace magalign {
namespace {

using V3 = std::array<double, 3>;

double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 unit_or(V3 a, V3 fallback) {
  const double n = std::sqrt(dot(a, a));
  return n > 1e-12 && std::isfinite(n) ? V3{a[0] / n, a[1] / n, a[2] / n} : fallback;
}

// The projection's frame: e1 (azimuth 0), e2, and the field b at the centre.
struct Basis {
  V3 e1, e2, b;
};

Basis basis_of(const V3& field) {
  Basis s;
  s.b = unit_or(field, {0, 0, 1});
  const V3 x = std::abs(s.b[0]) < 0.9 ? V3{1, 0, 0} : V3{0, 1, 0};
  const double xb = dot(x, s.b);
  s.e1 = unit_or({x[0] - xb * s.b[0], x[1] - xb * s.b[1], x[2] - xb * s.b[2]}, {1, 0, 0});
  s.e2 = {s.b[1] * s.e1[2] - s.b[2] * s.e1[1], s.b[2] * s.e1[0] - s.b[0] * s.e1[2], s.b[0] * s.e1[1] - s.b[1] * s.e1[0]};
  return s;
}

// The axis of the upper hemisphere at a disc point (radius clamped to 1).
V3 direction_at(const Basis& s, double x, double y) {
  const double r = std::min(1.0, std::hypot(x, y));
  const double theta = 2 * std::asin(r / std::numbers::sqrt2), psi = std::atan2(y, x);
  const double st = std::sin(theta), ct = std::cos(theta), cp = std::cos(psi), sp = std::sin(psi);
  V3 g;
  for (int k = 0; k < 3; ++k) g[k] = st * cp * s.e1[k] + st * sp * s.e2[k] + ct * s.b[k];
  return g;
}

}  // namespace

double pole_radius(double theta_rad) { return std::numbers::sqrt2 * std::sin(theta_rad / 2); }

PoleFigure pole_figure(const Frame& frame, int grid, double halfwidth_deg, int theta_bins) {
  if (frame.centre_m.empty() || frame.moment_dir.size() != frame.centre_m.size() ||
      frame.body.size() != frame.centre_m.size())
    throw std::invalid_argument("a pole figure needs a frame with spheres");
  if (grid < 9) throw std::invalid_argument("a pole figure needs a grid of 9 points a side or more");
  if (!(halfwidth_deg > 0 && halfwidth_deg < 90)) throw std::invalid_argument("the halfwidth must be in (0, 90) degrees");
  if (theta_bins < 1) throw std::invalid_argument("a pole figure needs one theta bin or more");
  const Basis s = basis_of({frame.field_dir[0], frame.field_dir[1], frame.field_dir[2]});
  PoleFigure pf;
  pf.grid = grid;
  pf.halfwidth_deg = halfwidth_deg;
  pf.alpha = frame.alpha;
  pf.t_s = frame.t_s;
  pf.stage = frame.stage;

  // One axis per body (the spheres of a clump share their body's axis), folded onto the
  // hemisphere about the field, binned on a fine grid of the disc: the kernel sums run
  // over the bins, whatever the number of bodies.
  constexpr int kFine = 64;  // bins 1/32 of the radius wide, 2.5 degrees at the centre
  std::vector<V3> bin_sum(kFine * kFine, V3{0, 0, 0});
  std::vector<double> bin_count(kFine * kFine, 0);
  std::vector<double> theta_count(theta_bins, 0);
  std::set<int> seen;
  double p2_sum = 0;
  for (std::size_t i = 0; i < frame.centre_m.size(); ++i) {
    if (!seen.insert(frame.body[i]).second) continue;
    V3 a = unit_or(frame.moment_dir[i], s.b);
    if (dot(a, s.b) < 0) a = {-a[0], -a[1], -a[2]};
    const double c = std::clamp(dot(a, s.b), 0.0, 1.0), theta = std::acos(c);
    p2_sum += 1.5 * c * c - 0.5;
    theta_count[std::min(theta_bins - 1, static_cast<int>(theta / (std::numbers::pi / 2) * theta_bins))] += 1;
    const double r = pole_radius(theta), psi = std::atan2(dot(a, s.e2), dot(a, s.e1));
    const double x = r * std::cos(psi), y = r * std::sin(psi);
    const int fi = std::clamp(static_cast<int>((x + 1) / 2 * kFine), 0, kFine - 1);
    const int fj = std::clamp(static_cast<int>((y + 1) / 2 * kFine), 0, kFine - 1);
    V3& sum = bin_sum[fj * kFine + fi];
    for (int k = 0; k < 3; ++k) sum[k] += a[k];
    bin_count[fj * kFine + fi] += 1;
  }
  const double n = static_cast<double>(seen.size());
  pf.n_axes = seen.size();
  pf.p2 = p2_sum / n;

  struct Bin {
    V3 dir;
    double weight;
  };
  std::vector<Bin> bins;
  for (int k = 0; k < kFine * kFine; ++k)
    if (bin_count[k] > 0) bins.push_back({unit_or(bin_sum[k], s.b), bin_count[k]});

  // Kernel w(t) = exp(kappa (|t| - 1)) of t = cos of the angle between axis and point; its
  // mean over random axes is (1 - exp(-kappa)) / kappa.
  const double kappa = std::numbers::ln2 / (1 - std::cos(halfwidth_deg * std::numbers::pi / 180));
  const double random_mean = (1 - std::exp(-kappa)) / kappa;
  const double negligible = 1 - std::log(1e8) / kappa;  // |t| below: w < 1e-8, left out
  pf.mrd.assign(static_cast<std::size_t>(grid) * grid, std::numeric_limits<double>::quiet_NaN());
  for (int j = 0; j < grid; ++j)
    for (int i = 0; i < grid; ++i) {
      const double x = -1 + 2.0 * i / (grid - 1), y = -1 + 2.0 * j / (grid - 1);
      if (std::hypot(x, y) > 1 + 1e-9) continue;
      const V3 g = direction_at(s, x, y);
      double sum = 0;
      for (const Bin& b : bins) {
        const double t = std::abs(dot(b.dir, g));
        if (t > negligible) sum += b.weight * std::exp(kappa * (t - 1));
      }
      const double v = sum / n / random_mean;
      pf.mrd[static_cast<std::size_t>(j) * grid + i] = v;
      pf.max_mrd = std::max(pf.max_mrd, v);
    }

  for (int k = 0; k < theta_bins; ++k) {
    const double lo = std::numbers::pi / 2 * k / theta_bins, hi = std::numbers::pi / 2 * (k + 1) / theta_bins;
    pf.theta_deg.push_back((k + 0.5) * 90.0 / theta_bins);
    pf.theta_mrd.push_back(theta_count[k] / n / (std::cos(lo) - std::cos(hi)));
  }
  return pf;
}

namespace {

const Rgb kInk = {0.12f, 0.12f, 0.12f};
const Rgb kField = {0.84f, 0.15f, 0.16f};

std::string format(const char* fmt, double a, double b = 0, double c = 0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

// The density at a disc point, bilinear between the grid points (those outside the disc
// take their nearest neighbour inside).
double density_at(const PoleFigure& pf, double x, double y) {
  const double gx = (x + 1) / 2 * (pf.grid - 1), gy = (y + 1) / 2 * (pf.grid - 1);
  const int i0 = std::clamp(static_cast<int>(gx), 0, pf.grid - 2), j0 = std::clamp(static_cast<int>(gy), 0, pf.grid - 2);
  const double fx = gx - i0, fy = gy - j0;
  double sum = 0, wsum = 0;
  for (int dj = 0; dj <= 1; ++dj)
    for (int di = 0; di <= 1; ++di) {
      const double v = pf.mrd[static_cast<std::size_t>(j0 + dj) * pf.grid + i0 + di];
      const double w = (di ? fx : 1 - fx) * (dj ? fy : 1 - fy);
      if (std::isfinite(v)) sum += w * v, wsum += w;
    }
  return wsum > 0 ? sum / wsum : 0;
}

void blit(Image& to, const Image& from, int x0, int y0) {
  for (int y = 0; y < from.height && y0 + y < to.height; ++y)
    for (int x = 0; x < from.width && x0 + x < to.width; ++x)
      for (int k = 0; k < 4; ++k)
        to.rgba[(static_cast<std::size_t>(y0 + y) * to.width + x0 + x) * 4 + k] =
            from.rgba[(static_cast<std::size_t>(y) * from.width + x) * 4 + k];
}

}  // namespace

Image draw_pole_figure(const PoleFigure& pf, int height) {
  if (height < kMinPoleFigureHeight || height > kMaxPoleFigureHeight)
    throw std::invalid_argument("height must be from " + std::to_string(kMinPoleFigureHeight) + " to " +
                                std::to_string(kMaxPoleFigureHeight) + " pixels, got " + std::to_string(height));
  const int H = height, W = 2 * H;
  Image image = Canvas::blank(W, H, {1, 1, 1});
  Canvas cv{image};
  const int ts = std::clamp(static_cast<int>(std::lround(H / 300.0)), 1, 6);
  const int line_h = text_line_height(ts), margin = std::max(4, H / 50);

  // Caption.
  const std::string when = pf.stage == Stage::packing ? std::string("packed bed") : format("t = %.3g \u00b5s", pf.t_s * 1e6);
  cv.text(margin, margin, "easy axes, equal area, B at the centre", kInk, ts);
  cv.text(margin, margin + line_h, when + format("   \u03b1 = %.3f   P2 = %.3f", pf.alpha, pf.p2), kInk, ts);
  cv.text(margin, margin + 2 * line_h, format("%.0f axes, %.0f\u00b0 halfwidth", static_cast<double>(pf.n_axes),
                                              pf.halfwidth_deg), kInk, ts);

  // The disc.
  const int top = margin + 3 * line_h + margin;
  const int bar_strip = 10 * ts + text_width("00 m.r.d.", ts) + margin;
  const double R = std::max(10.0, 0.5 * std::min<double>(H - top - 2 * margin - line_h, H - bar_strip - 2 * margin));
  const double cx = margin + R, cy = top + R;
  const double vmax = std::max(2.0, std::ceil(pf.max_mrd));
  std::vector<double> levels = {0.5};
  for (double l = 1; l <= pf.max_mrd && l < 1e6; l *= 2) levels.push_back(l);
  auto level_of = [&](double v) { return static_cast<int>(std::upper_bound(levels.begin(), levels.end(), v) - levels.begin()); };
  const int side = static_cast<int>(std::ceil(2 * R)) + 1;
  std::vector<int> lev(static_cast<std::size_t>(side) * side, -1);
  for (int py = 0; py < side; ++py)
    for (int px = 0; px < side; ++px) {
      const double x = (px + 0.5 - R) / R, y = -(py + 0.5 - R) / R;  // y up
      if (x * x + y * y > 1) continue;
      const double v = density_at(pf, x, y);
      lev[static_cast<std::size_t>(py) * side + px] = level_of(v);
      cv.fill(static_cast<int>(cx - R) + px, static_cast<int>(cy - R) + py, static_cast<int>(cx - R) + px + 1,
              static_cast<int>(cy - R) + py + 1, viridis(v / vmax));
    }
  for (int py = 0; py + 1 < side; ++py)
    for (int px = 0; px + 1 < side; ++px) {
      const int l = lev[static_cast<std::size_t>(py) * side + px];
      const int r = lev[static_cast<std::size_t>(py) * side + px + 1], d = lev[static_cast<std::size_t>(py + 1) * side + px];
      if (l >= 0 && ((r >= 0 && r != l) || (d >= 0 && d != l)))
        cv.fill(static_cast<int>(cx - R) + px, static_cast<int>(cy - R) + py, static_cast<int>(cx - R) + px + 1,
                static_cast<int>(cy - R) + py + 1, {1, 1, 1});
    }
  // Rim, the theta = 30 and 60 degree circles, the field at the centre.
  const double rim_w = std::max(1.0, H / 300.0);
  for (double theta_deg : {30.0, 60.0, 90.0}) {
    const double r = R * pole_radius(theta_deg * std::numbers::pi / 180);
    const int steps = 360;
    for (int k = 0; k < steps; ++k) {
      const double a0 = 2 * std::numbers::pi * k / steps, a1 = 2 * std::numbers::pi * (k + 1) / steps;
      if (theta_deg < 90 && k % 4 >= 2) continue;  // dashed
      cv.line(cx + r * std::cos(a0), cy + r * std::sin(a0), cx + r * std::cos(a1), cy + r * std::sin(a1),
              theta_deg < 90 ? 0.6 * rim_w : rim_w, theta_deg < 90 ? Rgb{0.85f, 0.85f, 0.85f} : kInk);
    }
  }
  cv.disc(cx, cy, 2.5 * rim_w, kField);
  cv.text(static_cast<int>(cx + 4 * rim_w), static_cast<int>(cy + 3 * rim_w), "B", kField, ts);
  cv.text(static_cast<int>(cx + R * pole_radius(std::numbers::pi / 6)) + 2, static_cast<int>(cy) - line_h, "30\u00b0",
          {0.5f, 0.5f, 0.5f}, ts);
  cv.text(static_cast<int>(cx + R * pole_radius(std::numbers::pi / 3)) + 2, static_cast<int>(cy) - line_h, "60\u00b0",
          {0.5f, 0.5f, 0.5f}, ts);

  // Colour bar, 0 to vmax m.r.d., with the contour levels marked.
  const int bx = static_cast<int>(cx + R) + 3 * margin, bw = std::max(6, H / 40);
  const int by = static_cast<int>(cy - R), bh = static_cast<int>(2 * R);
  for (int y = 0; y < bh; ++y) cv.fill(bx, by + y, bx + bw, by + y + 1, viridis(1 - static_cast<double>(y) / bh));
  cv.line(bx, by, bx + bw, by, 1, kInk), cv.line(bx, by + bh, bx + bw, by + bh, 1, kInk);
  cv.line(bx, by, bx, by + bh, 1, kInk), cv.line(bx + bw, by, bx + bw, by + bh, 1, kInk);
  std::vector<double> ticks = {0, vmax};
  for (double l : levels)
    if (l < vmax) ticks.push_back(l);
  std::sort(ticks.begin(), ticks.end());
  int last_label_y = std::numeric_limits<int>::max();
  for (auto v = ticks.rbegin(); v != ticks.rend(); ++v) {  // from the top; labels that would touch are left out
    const int y = by + static_cast<int>(std::lround(bh * (1 - *v / vmax)));
    cv.line(bx + bw, y, bx + bw + 2 * ts + 2, y, 1, kInk);
    if (last_label_y != std::numeric_limits<int>::max() && y - last_label_y < line_h && *v != 0) continue;
    cv.text(bx + bw + 3 * ts + 3, y - 7 * ts / 2, format("%g", *v), kInk, ts);
    last_label_y = y;
  }
  cv.text(bx, by + bh + margin / 2, "m.r.d.", kInk, ts);

  // The density against theta.
  PlotOptions po;
  po.width = std::max(kMinPlotSide, W - H);
  po.height = std::max(kMinPlotSide, H);
  po.title = "density against \u03b8";
  po.x_label = "\u03b8 between axis and B (\u00b0)";
  po.y_label = "m.r.d.";
  po.y_min = 0;
  double ymax = 1.5;
  for (double v : pf.theta_mrd) ymax = std::max(ymax, 1.1 * v);
  po.y_max = ymax;
  po.markers = true;
  const Plot plot = draw_plot({{"this frame", pf.theta_deg, pf.theta_mrd, {}}, {"random", {0, 90}, {1, 1}, {}}}, po);
  blit(image, plot.image, H, 0);
  return image;
}

}  // namespace magalign
