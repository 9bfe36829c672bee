#include "renderer.hpp"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "bitmap_font.hpp"
#include "canvas.hpp"

namespace magalign {
namespace {

// Spheres are ray-cast impostors: one camera-facing quad per sphere (instanced), and the
// fragment shader intersects the view ray with the sphere, shades it and writes its true
// depth. Exact silhouettes and intersections at 4 vertices a sphere, where a tessellated
// sphere would need hundreds.
constexpr const char* kSphereVs = R"(#version 330
layout(location = 0) in vec2 a_corner;
layout(location = 1) in vec4 i_sphere;  // centre, radius
layout(location = 2) in vec3 i_colour;
uniform mat4 u_view, u_proj;
uniform bool u_ortho;
out vec3 v_pos;
flat out vec3 v_centre;
flat out float v_radius;
flat out vec3 v_colour;
void main() {
  vec3 c = (u_view * vec4(i_sphere.xyz, 1.0)).xyz;
  float r = i_sphere.w;
  vec3 p;
  if (u_ortho) {
    p = c + vec3(a_corner * r, r);
  } else {
    // A quad through the centre, square to the line of sight: the cone of rays that
    // touch the sphere cuts it in a circle of radius r d / sqrt(d^2 - r^2).
    vec3 w = normalize(c);
    vec3 a = abs(w.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 u = normalize(cross(w, a));
    vec3 v = cross(u, w);
    float d2 = dot(c, c);
    float s = r * sqrt(d2 / max(d2 - r * r, 1e-6 * d2));
    p = c + (a_corner.x * u + a_corner.y * v) * s;
  }
  v_pos = p;
  v_centre = c;
  v_radius = r;
  v_colour = i_colour;
  gl_Position = u_proj * vec4(p, 1.0);
}
)";

// Light from the upper left, a little behind the viewer; where a surface faces the viewer
// it shows 0.91 of its colour plus a highlight of about 0.04.
constexpr const char* kShade = R"(
const vec3 kLight = vec3(-0.304, 0.391, 0.869);  // normalize(-0.35, 0.45, 1)
vec3 shade(vec3 base, vec3 n, vec3 to_eye) {
  float diffuse = max(dot(n, kLight), 0.0);
  float specular = pow(max(dot(n, normalize(kLight + to_eye)), 0.0), 48.0);
  return base * (0.32 + 0.68 * diffuse) + vec3(0.22 * specular);
}
)";

constexpr const char* kSphereFs = R"(
in vec3 v_pos;
flat in vec3 v_centre;
flat in float v_radius;
flat in vec3 v_colour;
uniform mat4 u_proj;
uniform bool u_ortho;
out vec4 o_colour;
void main() {
  vec3 origin = u_ortho ? vec3(v_pos.xy, 0.0) : vec3(0.0);
  vec3 dir = u_ortho ? vec3(0.0, 0.0, -1.0) : normalize(v_pos);
  vec3 oc = origin - v_centre;
  float b = dot(oc, dir);
  float disc = b * b - (dot(oc, oc) - v_radius * v_radius);
  if (disc < 0.0) discard;
  vec3 hit = origin + (-b - sqrt(disc)) * dir;
  vec3 n = (hit - v_centre) / v_radius;
  o_colour = vec4(shade(v_colour, n, -dir), 1.0);
  vec4 clip = u_proj * vec4(hit, 1.0);
  gl_FragDepth = 0.5 * clip.z / clip.w + 0.5;
}
)";

// Arrows: one mesh along +z (shaft, cone head, two caps), placed per instance. Each vertex
// is (cos, sin, kind); the kind says where on the arrow it sits (see arrow_mesh).
constexpr const char* kArrowVs = R"(#version 330
layout(location = 0) in vec3 a_vertex;
layout(location = 1) in vec3 i_base;
layout(location = 2) in vec3 i_dir;
layout(location = 3) in vec2 i_length_radius;
layout(location = 4) in vec3 i_colour;
uniform mat4 u_view, u_proj;
out vec3 v_pos;
out vec3 v_normal;
flat out vec3 v_colour;
void main() {
  float len = i_length_radius.x, r = i_length_radius.y;
  float head = min(0.45 * len, 4.0 * r), rh = 2.2 * r;
  vec2 cs = a_vertex.xy;
  int kind = int(a_vertex.z + 0.5);
  vec3 cone_n = normalize(vec3(cs * head, rh));
  float axial = 0.0, radial = 0.0;
  vec3 n = vec3(0.0, 0.0, -1.0);
  if (kind == 0) { radial = r; n = vec3(cs, 0.0); }
  else if (kind == 1) { axial = len - head; radial = r; n = vec3(cs, 0.0); }
  else if (kind == 2) { axial = len - head; radial = rh; n = cone_n; }
  else if (kind == 3) { axial = len; n = cone_n; }
  else if (kind == 4) { radial = r; }
  else if (kind == 6) { axial = len - head; radial = rh; }
  else if (kind == 7) { axial = len - head; }
  vec3 w = i_dir;
  vec3 a = abs(w.z) < 0.9 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
  vec3 u = normalize(cross(a, w));
  vec3 v = cross(w, u);
  vec3 world = i_base + w * axial + (u * cs.x + v * cs.y) * radial;
  vec4 p = u_view * vec4(world, 1.0);
  v_pos = p.xyz;
  v_normal = mat3(u_view) * (u * n.x + v * n.y + w * n.z);
  v_colour = i_colour;
  gl_Position = u_proj * p;
}
)";

constexpr const char* kArrowFs = R"(
in vec3 v_pos;
in vec3 v_normal;
flat in vec3 v_colour;
uniform bool u_ortho;
out vec4 o_colour;
void main() {
  vec3 to_eye = u_ortho ? vec3(0.0, 0.0, 1.0) : normalize(-v_pos);
  vec3 n = normalize(v_normal);
  if (dot(n, to_eye) < 0.0) n = -n;
  o_colour = vec4(shade(v_colour, n, to_eye), 1.0);
}
)";

constexpr const char* kLineVs = R"(#version 330
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_colour;
uniform mat4 u_view, u_proj;
flat out vec3 v_colour;
void main() {
  v_colour = a_colour;
  gl_Position = u_proj * (u_view * vec4(a_pos, 1.0));
}
)";

constexpr const char* kLineFs = R"(#version 330
flat in vec3 v_colour;
out vec4 o_colour;
void main() { o_colour = vec4(v_colour, 1.0); }
)";

// Many arrows (one per sphere) get the coarse mesh: vertex work dominates their cost.
constexpr int kArrowSegments = 16, kArrowSegmentsCoarse = 8;
constexpr std::size_t kCoarseArrowsFrom = 4096;

// Appends the (cos, sin, kind) vertices and triangle indices of an arrow of n segments.
// Kinds: 0 shaft bottom rim, 1 shaft top rim, 2 head base rim, 3 head tip, 4 bottom cap
// rim, 5 bottom cap centre, 6 head base cap rim, 7 head base cap centre.
void arrow_mesh(int n, std::vector<float>& vertices, std::vector<GLuint>& indices) {
  auto add = [&](double angle, int kind) {
    vertices.insert(vertices.end(), {static_cast<float>(std::cos(angle)), static_cast<float>(std::sin(angle)),
                                     static_cast<float>(kind)});
    return static_cast<GLuint>(vertices.size() / 3 - 1);
  };
  const double step = 2 * std::numbers::pi / n;
  std::vector<GLuint> ring[8];
  for (int kind : {0, 1, 2, 4, 6})
    for (int i = 0; i < n; ++i) ring[kind].push_back(add(i * step, kind));
  for (int i = 0; i < n; ++i) ring[3].push_back(add((i + 0.5) * step, 3));
  const GLuint bottom = add(0, 5), head_base = add(0, 7);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    indices.insert(indices.end(), {ring[0][i], ring[0][j], ring[1][j], ring[0][i], ring[1][j], ring[1][i]});
    indices.insert(indices.end(), {bottom, ring[4][j], ring[4][i]});
    indices.insert(indices.end(), {head_base, ring[6][j], ring[6][i]});
    indices.insert(indices.end(), {ring[2][i], ring[2][j], ring[3][i]});
  }
}

GLuint compile(GLenum type, const std::string& source) {
  const GLuint s = glCreateShader(type);
  const char* text = source.c_str();
  glShaderSource(s, 1, &text, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2000] = "";
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw RenderError(std::string("a shader does not compile: ") + log);
  }
  return s;
}

GLuint link(const std::string& vs, const std::string& fs) {
  const GLuint p = glCreateProgram();
  const GLuint v = compile(GL_VERTEX_SHADER, vs), f = compile(GL_FRAGMENT_SHADER, fs);
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2000] = "";
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    throw RenderError(std::string("a shader program does not link: ") + log);
  }
  return p;
}

// Per-instance attribute `location` of `size` floats at `offset` floats into a record of
// `stride` floats.
void instance_attribute(GLuint location, int size, int stride, int offset) {
  glEnableVertexAttribArray(location);
  glVertexAttribPointer(location, size, GL_FLOAT, GL_FALSE, stride * sizeof(float),
                        reinterpret_cast<const void*>(offset * sizeof(float)));
  glVertexAttribDivisor(location, 1);
}

void draw_colour_bar(Canvas& canvas, const Scene::ColourBar& bar) {
  if (!bar.show || bar.width <= 0 || bar.height <= 0 || bar.colours.empty()) return;
  const int n = static_cast<int>(bar.colours.size());
  for (int row = 0; row < bar.height; ++row) {
    const double f = 1 - (row + 0.5) / bar.height;  // 1 at the top
    const int k = std::clamp(static_cast<int>(std::lround(f * (n - 1))), 0, n - 1);
    canvas.fill(bar.x, bar.y + row, bar.x + bar.width, bar.y + row + 1, bar.colours[k]);
  }
  const int t = std::max(1, bar.text_scale / 2);  // line thickness
  const int x0 = bar.x - t, x1 = bar.x + bar.width + t, y0 = bar.y - t, y1 = bar.y + bar.height + t;
  canvas.fill(x0, y0, x1, bar.y, bar.ink);
  canvas.fill(x0, bar.y + bar.height, x1, y1, bar.ink);
  canvas.fill(x0, y0, bar.x, y1, bar.ink);
  canvas.fill(bar.x + bar.width, y0, x1, y1, bar.ink);
  const float span = bar.value_max - bar.value_min;
  for (std::size_t i = 0; i < bar.ticks.size(); ++i) {
    const float f = span != 0 ? (bar.value_max - bar.ticks[i]) / span : 0;
    const int y = bar.y + static_cast<int>(std::lround(f * (bar.height - 1)));
    canvas.fill(x1, y - t / 2, x1 + bar.tick_length, y - t / 2 + t, bar.ink);
    if (i < bar.tick_labels.size() && !bar.tick_labels[i].empty())
      canvas.text(x1 + bar.tick_length + 2 * bar.text_scale, y - 7 * bar.text_scale / 2, bar.tick_labels[i], bar.ink,
                  bar.text_scale);
  }
  if (!bar.title.empty()) {  // clear of the top tick's label, which reaches 3.5 scale above the bar
    const int w = text_width(bar.title, bar.text_scale);
    const int x = std::clamp(x0, 0, std::max(0, canvas.image.width - w));
    canvas.text(x, y0 - 13 * bar.text_scale, bar.title, bar.ink, bar.text_scale);
  }
}

}  // namespace

struct Renderer::Impl {
  Options options;
  OSMesaContext context = nullptr;
  std::vector<std::uint8_t> buffer;  // the OSMesa colour buffer, bottom row first
  int buffer_w = 0, buffer_h = 0;
  bool gl_ready = false;
  GLuint sphere_program = 0, arrow_program = 0, line_program = 0;
  GLuint sphere_vao = 0, arrow_vao = 0, line_vao = 0;
  GLuint quad_vbo = 0, sphere_vbo = 0, arrow_mesh_vbo = 0, arrow_ibo = 0, arrow_vbo = 0, line_vbo = 0;
  GLsizei arrow_index_count = 0, arrow_coarse_index_count = 0;
  float max_line_width = 1;
  std::string description;

  // Current on the calling thread only while drawing, so the next draw may come from
  // another thread.
  struct Release {
    ~Release() { OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0); }
  };

  void make_current(int w, int h) {
    const std::size_t bytes = static_cast<std::size_t>(w) * h * 4;
    if (buffer.size() != bytes) buffer.assign(bytes, 0);
    buffer_w = w, buffer_h = h;
    if (!OSMesaMakeCurrent(context, buffer.data(), GL_UNSIGNED_BYTE, w, h))
      throw RenderError("OSMesaMakeCurrent failed for a " + std::to_string(w) + " x " + std::to_string(h) + " buffer");
    if (!gl_ready) set_up_gl();
  }

  void set_up_gl() {
    const std::string version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
    description = std::string(reinterpret_cast<const char*>(glGetString(GL_RENDERER))) + ", OpenGL " + version;
    int major = 0, minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    if (major * 10 + minor < 33) throw RenderError("OpenGL 3.3 is needed, the OSMesa context has " + version);
    const std::string fs_head = std::string("#version 330\n") + kShade;
    sphere_program = link(kSphereVs, fs_head + kSphereFs);
    arrow_program = link(kArrowVs, fs_head + kArrowFs);
    line_program = link(kLineVs, kLineFs);

    const float quad[] = {-1, -1, 1, -1, -1, 1, 1, 1};
    glGenVertexArrays(1, &sphere_vao);
    glBindVertexArray(sphere_vao);
    glGenBuffers(1, &quad_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, quad_vbo);
    glBufferData(GL_ARRAY_BUFFER, sizeof quad, quad, GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
    glGenBuffers(1, &sphere_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, sphere_vbo);
    instance_attribute(1, 4, 7, 0);
    instance_attribute(2, 3, 7, 4);

    std::vector<float> mesh;
    std::vector<GLuint> indices;
    arrow_mesh(kArrowSegments, mesh, indices);
    arrow_index_count = static_cast<GLsizei>(indices.size());
    arrow_mesh(kArrowSegmentsCoarse, mesh, indices);
    arrow_coarse_index_count = static_cast<GLsizei>(indices.size()) - arrow_index_count;
    glGenVertexArrays(1, &arrow_vao);
    glBindVertexArray(arrow_vao);
    glGenBuffers(1, &arrow_mesh_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, arrow_mesh_vbo);
    glBufferData(GL_ARRAY_BUFFER, mesh.size() * sizeof(float), mesh.data(), GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
    glGenBuffers(1, &arrow_ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, arrow_ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, indices.size() * sizeof(GLuint), indices.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &arrow_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, arrow_vbo);
    instance_attribute(1, 3, 11, 0);
    instance_attribute(2, 3, 11, 3);
    instance_attribute(3, 2, 11, 6);
    instance_attribute(4, 3, 11, 8);

    glGenVertexArrays(1, &line_vao);
    glBindVertexArray(line_vao);
    glGenBuffers(1, &line_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, line_vbo);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<const void*>(3 * sizeof(float)));
    glBindVertexArray(0);

    GLfloat range[2] = {1, 1};
    glGetFloatv(GL_ALIASED_LINE_WIDTH_RANGE, range);
    max_line_width = std::max(1.0f, range[1]);
    if (GLenum e = glGetError(); e != GL_NO_ERROR) throw RenderError("OpenGL set-up failed, error " + std::to_string(e));
    gl_ready = true;
  }

  void set_camera(GLuint program, const CameraMatrices& m, bool ortho) {
    glUseProgram(program);
    glUniformMatrix4fv(glGetUniformLocation(program, "u_view"), 1, GL_FALSE, m.view.data());
    glUniformMatrix4fv(glGetUniformLocation(program, "u_proj"), 1, GL_FALSE, m.projection.data());
    if (GLint loc = glGetUniformLocation(program, "u_ortho"); loc >= 0) glUniform1i(loc, ortho ? 1 : 0);
  }
};

Renderer::Renderer() : Renderer(Options{}) {}

Renderer::Renderer(Options options) : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  const int attribs[] = {OSMESA_FORMAT,        OSMESA_RGBA, OSMESA_DEPTH_BITS,           24,
                         OSMESA_STENCIL_BITS,  0,           OSMESA_ACCUM_BITS,           0,
                         OSMESA_PROFILE,       OSMESA_COMPAT_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION, 3,   OSMESA_CONTEXT_MINOR_VERSION, 3,
                         0};
  impl_->context = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!impl_->context) throw RenderError("cannot create an OSMesa context (OpenGL 3.3, 24-bit depth)");
  try {
    Impl::Release release;
    impl_->make_current(kMinImageSide, kMinImageSide);
  } catch (...) {
    OSMesaDestroyContext(impl_->context);
    throw;
  }
}

Renderer::~Renderer() {
  if (impl_ && impl_->context) OSMesaDestroyContext(impl_->context);
}

std::string Renderer::gl_description() const { return impl_->description; }

Image Renderer::draw(const Scene& scene) {
  for (auto [name, v] : {std::pair{"width", scene.width}, std::pair{"height", scene.height}})
    if (v < kMinImageSide || v > kMaxImageSide)
      throw std::invalid_argument(std::string(name) + " must be from " + std::to_string(kMinImageSide) + " to " +
                                  std::to_string(kMaxImageSide) + " pixels, got " + std::to_string(v));
  Impl& I = *impl_;
  int ss = std::max(1, I.options.supersample);
  while (ss > 1 && static_cast<long>(scene.width) * scene.height * ss * ss > kMaxSupersampledPixels) --ss;
  const int W = scene.width * ss, H = scene.height * ss;
  Impl::Release release;
  I.make_current(W, H);

  // The 3D viewport, clamped to the image, in GL's bottom-up pixels.
  Scene::Viewport vp = scene.viewport.width > 0 ? scene.viewport : Scene::Viewport{0, 0, scene.width, scene.height};
  vp.x = std::clamp(vp.x, 0, scene.width - 1), vp.y = std::clamp(vp.y, 0, scene.height - 1);
  vp.width = std::clamp(vp.width, 1, scene.width - vp.x), vp.height = std::clamp(vp.height, 1, scene.height - vp.y);
  glViewport(vp.x * ss, (scene.height - vp.y - vp.height) * ss, vp.width * ss, vp.height * ss);
  glDisable(GL_SCISSOR_TEST);
  glClearColor(scene.background[0], scene.background[1], scene.background[2], 1);
  glClearDepth(1);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);

  // Clip planes just around what is drawn.
  const float aspect = static_cast<float>(vp.width) / vp.height;
  const CameraMatrices probe = camera_matrices(scene.camera, aspect, 1, 2);
  float dmin = 1e30f, dmax = -1e30f;
  auto depth_of = [&](const Vec3f& p, float pad) {
    const auto& v = probe.view;
    const float d = -(v[2] * p[0] + v[6] * p[1] + v[10] * p[2] + v[14]);
    dmin = std::min(dmin, d - pad), dmax = std::max(dmax, d + pad);
  };
  for (const auto& s : scene.spheres) depth_of(s.centre, s.radius);
  for (const auto& a : scene.arrows) {
    depth_of(a.base, 2.2f * a.shaft_radius);
    depth_of({a.base[0] + a.length * a.direction[0], a.base[1] + a.length * a.direction[1],
              a.base[2] + a.length * a.direction[2]},
             2.2f * a.shaft_radius);
  }
  for (const auto& l : scene.lines) depth_of(l.from, 0), depth_of(l.to, 0);
  if (dmin > dmax) dmin = 1, dmax = 2;
  const float pad = 0.01f * (dmax - dmin) + 1e-3f;
  float near = dmin - pad, far = dmax + pad;
  if (!scene.camera.orthographic) near = std::max(near, 1e-3f * far);
  const CameraMatrices m = camera_matrices(scene.camera, aspect, near, far);
  const bool ortho = scene.camera.orthographic;

  if (!scene.spheres.empty()) {
    std::vector<float> data;
    data.reserve(scene.spheres.size() * 7);
    for (const auto& s : scene.spheres)
      data.insert(data.end(), {s.centre[0], s.centre[1], s.centre[2], s.radius, s.colour[0], s.colour[1], s.colour[2]});
    I.set_camera(I.sphere_program, m, ortho);
    glBindVertexArray(I.sphere_vao);
    glBindBuffer(GL_ARRAY_BUFFER, I.sphere_vbo);
    glBufferData(GL_ARRAY_BUFFER, data.size() * sizeof(float), data.data(), GL_STREAM_DRAW);
    glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, static_cast<GLsizei>(scene.spheres.size()));
  }
  if (!scene.arrows.empty()) {
    std::vector<float> data;
    data.reserve(scene.arrows.size() * 11);
    for (const auto& a : scene.arrows)
      data.insert(data.end(), {a.base[0], a.base[1], a.base[2], a.direction[0], a.direction[1], a.direction[2], a.length,
                               a.shaft_radius, a.colour[0], a.colour[1], a.colour[2]});
    I.set_camera(I.arrow_program, m, ortho);
    glBindVertexArray(I.arrow_vao);
    glBindBuffer(GL_ARRAY_BUFFER, I.arrow_vbo);
    glBufferData(GL_ARRAY_BUFFER, data.size() * sizeof(float), data.data(), GL_STREAM_DRAW);
    const bool coarse = scene.arrows.size() >= kCoarseArrowsFrom;
    glDrawElementsInstanced(GL_TRIANGLES, coarse ? I.arrow_coarse_index_count : I.arrow_index_count, GL_UNSIGNED_INT,
                            reinterpret_cast<const void*>(coarse ? I.arrow_index_count * sizeof(GLuint) : 0),
                            static_cast<GLsizei>(scene.arrows.size()));
  }
  if (!scene.lines.empty()) {
    std::vector<float> data;
    data.reserve(scene.lines.size() * 12);
    for (const auto& l : scene.lines)
      data.insert(data.end(), {l.from[0], l.from[1], l.from[2], l.colour[0], l.colour[1], l.colour[2], l.to[0], l.to[1],
                               l.to[2], l.colour[0], l.colour[1], l.colour[2]});
    I.set_camera(I.line_program, m, ortho);
    glBindVertexArray(I.line_vao);
    glBindBuffer(GL_ARRAY_BUFFER, I.line_vbo);
    glBufferData(GL_ARRAY_BUFFER, data.size() * sizeof(float), data.data(), GL_STREAM_DRAW);
    glLineWidth(std::clamp(scene.line_width_px * ss, 1.0f, I.max_line_width));
    glDrawArrays(GL_LINES, 0, static_cast<GLsizei>(scene.lines.size() * 2));
  }
  glBindVertexArray(0);
  glFinish();
  if (GLenum e = glGetError(); e != GL_NO_ERROR)
    throw RenderError(e == GL_OUT_OF_MEMORY ? std::string("OpenGL ran out of memory") : "OpenGL error " + std::to_string(e));

  // Average ss x ss blocks, top row first.
  Image img;
  img.width = scene.width, img.height = scene.height;
  img.rgba.resize(static_cast<std::size_t>(img.width) * img.height * 4);
  const int n = ss * ss;
  for (int y = 0; y < img.height; ++y) {
    std::uint8_t* out = &img.rgba[static_cast<std::size_t>(y) * img.width * 4];
    for (int x = 0; x < img.width; ++x, out += 4) {
      int sum[3] = {0, 0, 0};
      for (int j = 0; j < ss; ++j) {
        const std::uint8_t* in = &I.buffer[(static_cast<std::size_t>(H - 1 - (y * ss + j)) * W + x * ss) * 4];
        for (int i = 0; i < ss; ++i, in += 4) sum[0] += in[0], sum[1] += in[1], sum[2] += in[2];
      }
      for (int c = 0; c < 3; ++c) out[c] = static_cast<std::uint8_t>((sum[c] + n / 2) / n);
      out[3] = 255;
    }
  }

  Canvas canvas{img};
  for (const auto& l : scene.labels)
    if (auto p = project_to_pixel(scene, l.anchor))
      canvas.text(static_cast<int>(std::lround((*p)[0])), static_cast<int>(std::lround((*p)[1] - 3.5f * l.scale)),
                  l.utf8, l.colour, l.scale);
  for (const auto& t : scene.texts) canvas.text(t.x, t.y, t.utf8, t.colour, t.scale);
  draw_colour_bar(canvas, scene.colour_bar);
  return img;
}

std::string Renderer::png(const Scene& scene, int png_level) { return encode_png(draw(scene), png_level); }

}  // namespace magalign
