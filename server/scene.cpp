#include "scene.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "bitmap_font.hpp"

namespace magalign {
namespace {

using V3 = std::array<double, 3>;

V3 operator+(V3 a, V3 b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
V3 operator-(V3 a, V3 b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 operator*(double s, V3 a) { return {s * a[0], s * a[1], s * a[2]}; }
double dot(V3 a, V3 b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 cross(V3 a, V3 b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
double norm(V3 a) { return std::sqrt(dot(a, a)); }
// a / |a|, or fallback when a is (nearly) zero or not finite.
V3 unit_or(V3 a, V3 fallback) {
  const double n = norm(a);
  return n > 1e-9 && std::isfinite(n) ? (1 / n) * a : fallback;
}
Vec3f to_f(V3 a) { return {static_cast<float>(a[0]), static_cast<float>(a[1]), static_cast<float>(a[2])}; }
V3 to_d(const Vec3f& a) { return {a[0], a[1], a[2]}; }

const Rgb kInk = {0.12f, 0.12f, 0.12f};
const Rgb kEdge = {0.30f, 0.30f, 0.30f};
const Rgb kFieldColour = {0.84f, 0.15f, 0.16f};  // a red no viridis entry comes near

struct ViewBasis {
  V3 back, up, right;  // back: from the target towards the eye
};

ViewBasis view_basis(View view, V3 field) {
  V3 back{0, -1, 0}, up{0, 0, 1};
  switch (view) {
    case View::iso:
      back = unit_or({0.95, -1.5, 1.0}, {0, -1, 0});
      up = {0, 0, 1};
      break;
    case View::front: {
      // Look along the part of +y perpendicular to the field, so the field lies in the
      // image plane; image up is +z as far as that allows.
      const V3 forward = unit_or(V3{0, 1, 0} - dot({0, 1, 0}, field) * field, {1, 0, 0});
      back = -1 * forward;
      up = unit_or(V3{0, 0, 1} - dot({0, 0, 1}, back) * back, field);
      break;
    }
    case View::top:
      back = {0, 0, 1};
      up = {0, 1, 0};
      break;
  }
  ViewBasis b;
  b.back = back;
  b.right = unit_or(cross(up, back), {1, 0, 0});
  b.up = cross(back, b.right);
  return b;
}

std::string format(const char* fmt, double a, double b = 0) {
  char buf[128];
  std::snprintf(buf, sizeof buf, fmt, a, b);
  return buf;
}

}  // namespace

const char* view_name(View v) {
  switch (v) {
    case View::iso: return "iso";
    case View::front: return "front";
    case View::top: return "top";
  }
  return "?";
}

std::optional<View> parse_view(std::string_view name) {
  for (View v : {View::iso, View::front, View::top})
    if (name == view_name(v)) return v;
  return std::nullopt;
}

void check_render_options(const RenderOptions& o) {
  auto side = [](const char* field, int v) {
    if (v < kMinImageSide || v > kMaxImageSide)
      throw std::invalid_argument(std::string(field) + " must be from " + std::to_string(kMinImageSide) + " to " +
                                  std::to_string(kMaxImageSide) + " pixels, got " + std::to_string(v));
  };
  side("width", o.width);
  side("height", o.height);
  if (!(o.slab_d >= 0) || !std::isfinite(o.slab_d))
    throw std::invalid_argument("slab_d must be 0 (the whole bed) or a positive thickness in particle diameters");
}

Scene build_scene(const Frame& frame, const RenderOptions& o) {
  check_render_options(o);
  Scene s;
  s.width = o.width;
  s.height = o.height;
  const std::size_t n = frame.centre_m.size();

  // Scene lengths in particle diameters (the mean, for mixed sizes).
  double sum_r = 0;
  for (double r : frame.radius_m) sum_r += r;
  const double unit = sum_r > 0 ? 2 * sum_r / static_cast<double>(frame.radius_m.size())
                      : frame.side_m > 0 ? frame.side_m / 10 : 1.0;
  const double side = frame.side_m / unit, lid = frame.lid_m / unit;
  const V3 field = unit_or({frame.field_dir[0], frame.field_dir[1], frame.field_dir[2]}, {0, 0, 1});
  const V3 centre = {side / 2, side / 2, lid / 2};
  const ViewBasis basis = view_basis(o.view, field);

  // Spheres, optionally only those in the slab.
  const double half_slab = o.slab_d / 2;
  // With arrows, smaller spheres leave the arrow heads in sight.
  const float sphere_scale = o.arrows ? 0.4f : 1.0f;
  s.spheres.reserve(n);
  if (o.arrows) s.arrows.reserve(n + 1);
  for (std::size_t i = 0; i < n; ++i) {
    const V3 c = (1 / unit) * V3{frame.centre_m[i][0], frame.centre_m[i][1], frame.centre_m[i][2]};
    if (o.slab_d > 0 && std::abs(dot(c - centre, basis.back)) > half_slab) continue;
    const V3 m = unit_or({frame.moment_dir[i][0], frame.moment_dir[i][1], frame.moment_dir[i][2]}, field);
    const Rgb colour = cos_phi_colour(dot(m, field));
    const double r = frame.radius_m[i] / unit;
    s.spheres.push_back({to_f(c), static_cast<float>(r) * sphere_scale, colour});
    if (o.arrows) s.arrows.push_back({to_f(c - 0.75 * r * m), to_f(m), static_cast<float>(1.7 * r),
                                      static_cast<float>(0.1 * r), colour});
  }

  // Legend layout: caption lines on top, the colour bar in a strip on the right.
  const int small_side = std::min(o.width, o.height);
  const bool text = o.legend && small_side >= 200;
  const int ts = std::clamp(static_cast<int>(std::lround(small_side / 340.0)), 1, 8);
  const int margin = std::max(4, static_cast<int>(std::lround(0.02 * small_side)));
  const int line_h = text_line_height(ts);
  s.viewport = {0, 0, o.width, o.height};
  if (o.legend) {
    Scene::ColourBar& bar = s.colour_bar;
    bar.show = true;
    bar.width = std::max(6, static_cast<int>(std::lround(0.025 * o.width)));
    bar.height = static_cast<int>(std::lround(0.5 * o.height));
    bar.colours.assign(viridis_table().begin(), viridis_table().end());
    bar.ticks = {-1, -0.5f, 0, 0.5f, 1};
    bar.tick_labels = text ? std::vector<std::string>{"-1", "", "0", "", "+1"} : std::vector<std::string>(5);
    bar.title = text ? "cos \u03c6" : "";
    bar.ink = kInk;
    bar.text_scale = ts;
    bar.tick_length = std::max(2, bar.width / 2);
    const int labels_w = text ? bar.tick_length + ts * 2 + text_width("+1", ts) : bar.tick_length;
    const int strip = margin + std::max(bar.width + labels_w, text ? text_width(bar.title, ts) : 0) + margin;
    bar.x = o.width - strip + margin;
    bar.y = (o.height - bar.height) / 2;
    s.viewport.width = o.width - strip;
  }
  if (text) {
    // Caption parts, wrapped at ", " to the image width.
    std::vector<std::string> parts = {
        frame.stage == Stage::packing ? format("packed bed, easy axes: \u03b1 = %.3f", frame.alpha)
                                      : format("t = %.3g \u00b5s   \u03b1 = %.3f", frame.t_s * 1e6, frame.alpha)};
    std::vector<std::string> second = {std::to_string(n) + " spheres", std::string(view_name(o.view)) + " view"};
    if (o.slab_d > 0) second.push_back(format("slab %.3g d: %.0f shown", o.slab_d, static_cast<double>(s.spheres.size())));
    if (o.arrows) second.push_back("moment arrows");
    const double towards = dot(field, basis.back);  // the field seen end on
    if (std::abs(towards) > 0.9) second.push_back(towards > 0 ? "B out of the image" : "B into the image");
    std::string line;
    for (const std::string& part : second) {
      const std::string longer = line.empty() ? part : line + ", " + part;
      if (!line.empty() && text_width(longer, ts) > o.width - 2 * margin) {
        parts.push_back(line + ",");
        line = part;
      } else {
        line = longer;
      }
    }
    parts.push_back(line);
    for (std::size_t i = 0; i < parts.size(); ++i)
      s.texts.push_back({margin, margin + static_cast<int>(i) * line_h, parts[i], kInk, ts});
    const int caption_h = margin + static_cast<int>(parts.size()) * line_h + margin / 2;
    s.viewport.y = caption_h;
    s.viewport.height = std::max(1, o.height - caption_h);
  }

  // Container edges.
  const std::array<V3, 8> corner = {V3{0, 0, 0},       V3{side, 0, 0},   V3{side, side, 0}, V3{0, side, 0},
                                    V3{0, 0, lid},     V3{side, 0, lid}, V3{side, side, lid}, V3{0, side, lid}};
  static constexpr int kEdges[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                                        {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  for (const auto& e : kEdges) s.lines.push_back({to_f(corner[e[0]]), to_f(corner[e[1]]), kEdge});
  s.line_width_px = std::max(1.0f, std::round(small_side / 512.0f));

  // The field: an arrow beside the container, on its left in the image, about half as
  // long as the container looks high (a flat bed gets a shorter one).
  const double size = std::max({side, lid, 1.0});
  double extent_left = 0, extent_up = 0;
  for (const V3& c : corner) {
    extent_left = std::max(extent_left, -dot(c - centre, basis.right));
    extent_up = std::max(extent_up, 2 * std::abs(dot(c - centre, basis.up)));
  }
  const double field_len = 0.45 * std::clamp(extent_up, 0.25 * size, size), field_shaft = 0.055 * field_len;
  const V3 field_mid = centre - (extent_left + 0.1 * size + 2.2 * field_shaft) * basis.right;
  const V3 field_base = field_mid - (field_len / 2) * field;
  const V3 field_tip = field_mid + (field_len / 2) * field;
  s.arrows.push_back({to_f(field_base), to_f(field), static_cast<float>(field_len), static_cast<float>(field_shaft),
                      kFieldColour});
  if (text) s.labels.push_back({to_f(field_tip + (2.5 * field_shaft) * basis.right), "B", kFieldColour, ts});

  // The camera frames the container and the field arrow in the viewport.
  std::vector<V3> fit(corner.begin(), corner.end());
  for (const V3& p : {field_base, field_tip})
    for (double sx : {-1.0, 1.0})
      for (double sy : {-1.0, 1.0}) fit.push_back(p + (2.2 * field_shaft) * (sx * basis.right + sy * basis.up));
  const double aspect = static_cast<double>(s.viewport.width) / s.viewport.height;
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (const V3& p : fit) {
    xmin = std::min(xmin, dot(p - centre, basis.right)), xmax = std::max(xmax, dot(p - centre, basis.right));
    ymin = std::min(ymin, dot(p - centre, basis.up)), ymax = std::max(ymax, dot(p - centre, basis.up));
  }
  const V3 target = centre + (0.5 * (xmin + xmax)) * basis.right + (0.5 * (ymin + ymax)) * basis.up;
  Scene::Camera& cam = s.camera;
  cam.target = to_f(target);
  cam.up = to_f(basis.up);
  constexpr double kMargin = 1.08;
  if (o.view == View::iso) {
    cam.orthographic = false;
    cam.fov_y_deg = 30;
    const double ty = std::tan(cam.fov_y_deg * std::numbers::pi / 360), tx = ty * aspect;
    double dist = 0;
    for (const V3& p : fit) {
      const V3 q = p - target;
      dist = std::max(dist, dot(q, basis.back) + kMargin * std::max(std::abs(dot(q, basis.right)) / tx,
                                                                     std::abs(dot(q, basis.up)) / ty));
    }
    cam.eye = to_f(target + dist * basis.back);
  } else {
    cam.orthographic = true;
    cam.half_height = static_cast<float>(kMargin * std::max(0.5 * (ymax - ymin), 0.5 * (xmax - xmin) / aspect));
    cam.eye = to_f(target + (2 * size + 10) * basis.back);
  }
  return s;
}

CameraMatrices camera_matrices(const Scene::Camera& c, float aspect, float near, float far) {
  const V3 eye = to_d(c.eye);
  const V3 f = unit_or(to_d(c.target) - eye, {0, 0, -1});
  const V3 r = unit_or(cross(f, to_d(c.up)), unit_or(cross(f, {0, 1, 0}), {1, 0, 0}));
  const V3 u = cross(r, f);
  CameraMatrices m;
  auto& v = m.view;  // column-major: v[col * 4 + row]
  v = {static_cast<float>(r[0]), static_cast<float>(u[0]), static_cast<float>(-f[0]), 0,
       static_cast<float>(r[1]), static_cast<float>(u[1]), static_cast<float>(-f[1]), 0,
       static_cast<float>(r[2]), static_cast<float>(u[2]), static_cast<float>(-f[2]), 0,
       static_cast<float>(-dot(r, eye)), static_cast<float>(-dot(u, eye)), static_cast<float>(dot(f, eye)), 1};
  auto& p = m.projection;
  p.fill(0);
  if (c.orthographic) {
    const float h = c.half_height, w = h * aspect;
    p[0] = 1 / w;
    p[5] = 1 / h;
    p[10] = -2 / (far - near);
    p[14] = -(far + near) / (far - near);
    p[15] = 1;
  } else {
    const float t = 1 / std::tan(c.fov_y_deg * std::numbers::pi_v<float> / 360);
    p[0] = t / aspect;
    p[5] = t;
    p[10] = -(far + near) / (far - near);
    p[11] = -1;
    p[14] = -2 * far * near / (far - near);
  }
  return m;
}

std::optional<std::array<float, 2>> project_to_pixel(const Scene& s, const Vec3f& point) {
  const Scene::Viewport vp = s.viewport.width > 0 ? s.viewport : Scene::Viewport{0, 0, s.width, s.height};
  const CameraMatrices m = camera_matrices(s.camera, static_cast<float>(vp.width) / vp.height, 1, 2);
  float view[4], clip[4];
  for (int row = 0; row < 4; ++row)
    view[row] = m.view[row] * point[0] + m.view[4 + row] * point[1] + m.view[8 + row] * point[2] + m.view[12 + row];
  for (int row = 0; row < 4; ++row)
    clip[row] = m.projection[row] * view[0] + m.projection[4 + row] * view[1] + m.projection[8 + row] * view[2] +
                m.projection[12 + row] * view[3];
  if (!(clip[3] > 0)) return std::nullopt;
  const float nx = clip[0] / clip[3], ny = clip[1] / clip[3];
  return std::array<float, 2>{vp.x + 0.5f * (nx + 1) * vp.width, vp.y + 0.5f * (1 - ny) * vp.height};
}

}  // namespace magalign
