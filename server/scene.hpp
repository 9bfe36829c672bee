// What a picture of the bed shows, as plain data (DESIGN §11: build the scene, then draw
// it). build_scene turns a Frame into a Scene; the Renderer draws any Scene and knows
// nothing of the simulation. No Eigen here: this header is meant to sit beside httplib.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "colour_map.hpp"
#include "simulation.hpp"

namespace magalign {

using Vec3f = std::array<float, 3>;

inline constexpr int kMinImageSide = 64, kMaxImageSide = 4096;  // pixels, each side

// Lengths are in scene units (build_scene: particle diameters); pixel positions count from
// the image's top-left corner, x to the right, y down.
struct Scene {
  struct Sphere {
    Vec3f centre{};
    float radius = 0;
    Rgb colour{};
  };
  struct Arrow {  // a shaft with a cone head, from base to base + length * direction
    Vec3f base{};
    Vec3f direction{0, 0, 1};  // unit
    float length = 0;
    float shaft_radius = 0;  // the head is 2.2 times wider
    Rgb colour{};
  };
  struct Line {
    Vec3f from{}, to{};
    Rgb colour{};
  };
  struct Camera {
    Vec3f eye{0, -10, 0}, target{0, 0, 0}, up{0, 0, 1};
    bool orthographic = false;
    float fov_y_deg = 30;    // perspective: vertical field of view
    float half_height = 1;   // orthographic: half the visible height, scene units
  };
  struct Text {  // a line of text; its top-left corner at (x, y)
    int x = 0, y = 0;
    std::string utf8;  // ASCII and a few Greek letters (alpha, phi, mu); others show as a box
    Rgb colour{};
    int scale = 1;  // glyphs are 5 x 7 pixels times scale
  };
  struct Label {  // text beside the projection of a scene point (left-centre at the point)
    Vec3f anchor{};
    std::string utf8;
    Rgb colour{};
    int scale = 1;
  };
  struct ColourBar {  // value_max at the top
    bool show = false;
    int x = 0, y = 0, width = 0, height = 0;  // the bar itself, pixels
    float value_min = -1, value_max = 1;
    std::vector<Rgb> colours;               // value_min to value_max, evenly spaced
    std::vector<float> ticks;               // values with a tick mark on the bar's right side
    std::vector<std::string> tick_labels;   // one per tick, "" for none
    std::string title;                      // above the bar
    Rgb ink{0.15f, 0.15f, 0.15f};           // outline, ticks and text
    int tick_length = 4;                    // pixels
    int text_scale = 1;
  };
  struct Viewport {  // where the 3D part is drawn, pixels; width 0: the whole image
    int x = 0, y = 0, width = 0, height = 0;
  };

  int width = 1024, height = 1024;  // kMinImageSide ... kMaxImageSide
  Rgb background{1, 1, 1};
  Camera camera;
  Viewport viewport;
  std::vector<Sphere> spheres;
  std::vector<Arrow> arrows;
  std::vector<Line> lines;
  float line_width_px = 1;
  std::vector<Label> labels;
  std::vector<Text> texts;
  ColourBar colour_bar;
};

enum class View { iso, front, top };
inline constexpr const char* kViewNames = "iso, front, top";
const char* view_name(View v);
std::optional<View> parse_view(std::string_view name);

struct RenderOptions {
  int width = 1024, height = 1024;  // pixels
  View view = View::iso;
  // > 0: only the spheres whose centre lies in a slab this thick (in particle diameters)
  // through the container's centre, perpendicular to the view direction.
  double slab_d = 0;
  bool arrows = false;  // an arrow along each sphere's moment (the spheres drawn smaller)
  bool legend = true;   // colour bar, caption and the field's label
};

// Throws std::invalid_argument naming the field (width, height, slab_d) and what it may be.
void check_render_options(const RenderOptions& options);

// Spheres coloured by cos phi = moment_dir . field_dir on viridis over [-1, 1], the
// container's 12 edges, the field as an arrow beside the container, the camera of the view
// and the legend. Every sphere of the frame is drawn, whatever body owns it (a clump shows
// as its spheres). Throws std::invalid_argument as check_render_options.
Scene build_scene(const Frame& frame, const RenderOptions& options);

// The camera's matrices, column-major as OpenGL takes them; aspect = width / height of the
// viewport, near and far the depths (> 0) of the clip planes.
struct CameraMatrices {
  std::array<float, 16> view{}, projection{};
};
CameraMatrices camera_matrices(const Scene::Camera& camera, float aspect, float near, float far);

// Where a scene point lands in the image, pixels; nullopt behind a perspective camera.
std::optional<std::array<float, 2>> project_to_pixel(const Scene& scene, const Vec3f& point);

}  // namespace magalign
