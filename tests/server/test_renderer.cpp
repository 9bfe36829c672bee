// The picture pipeline: colour map, font, frame files, scenes of frames, the OSMesa
// renderer and PNG encoding.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>
#include <tuple>

#include <unistd.h>

#include <gtest/gtest.h>

#include "bitmap_font.hpp"
#include "colour_map.hpp"
#include "frame_file.hpp"
#include "png_reader.hpp"
#include "renderer.hpp"
#include "result_files.hpp"
#include "scene.hpp"

namespace magalign {
namespace {

using png_reader::decode_png;
using png_reader::DecodedPng;

constexpr double kD = 1e-6;  // particle diameter of the test frames, m

// A 10 d x 10 d x 10 d container, field along +z, spheres of 1 d at the given centres (in
// diameters) with the given moment directions.
Frame frame_of(const std::vector<std::array<double, 3>>& centres_d, const std::vector<std::array<double, 3>>& moments) {
  Frame f;
  f.side_m = 10 * kD;
  f.lid_m = 10 * kD;
  f.t_s = 2e-6;
  for (std::size_t i = 0; i < centres_d.size(); ++i) {
    f.centre_m.push_back({centres_d[i][0] * kD, centres_d[i][1] * kD, centres_d[i][2] * kD});
    f.moment_dir.push_back(moments[i]);
    f.radius_m.push_back(0.5 * kD);
    f.body.push_back(static_cast<int>(i));
  }
  return f;
}

std::array<int, 3> pixel(const Image& img, std::array<float, 2> at) {
  const int x = static_cast<int>(at[0]), y = static_cast<int>(at[1]);
  EXPECT_TRUE(x >= 0 && x < img.width && y >= 0 && y < img.height) << x << ", " << y;
  const std::uint8_t* p = &img.rgba[(static_cast<std::size_t>(y) * img.width + x) * 4];
  return {p[0], p[1], p[2]};
}

std::array<int, 3> bytes(const Rgb& c) {
  return {static_cast<int>(std::lround(c[0] * 255)), static_cast<int>(std::lround(c[1] * 255)),
          static_cast<int>(std::lround(c[2] * 255))};
}

int distance(std::array<int, 3> a, std::array<int, 3> b) {
  int d = 0;
  for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(a[c] - b[c]));
  return d;
}

// The one Renderer of these tests (a context costs tens of milliseconds).
Renderer& renderer() {
  static Renderer r;
  return r;
}

// --- colour map and font ------------------------------------------------------------

TEST(ColourMap, ViridisEndsAndSmoothRisingLuminance) {
  const auto& t = viridis_table();
  ASSERT_EQ(t.size(), 256u);
  EXPECT_EQ(bytes(t.front()), (std::array<int, 3>{68, 1, 84}));     // #440154
  EXPECT_EQ(bytes(t.back()), (std::array<int, 3>{253, 231, 37}));   // #fde725
  EXPECT_EQ(bytes(cos_phi_colour(-1)), bytes(t.front()));
  EXPECT_EQ(bytes(cos_phi_colour(1)), bytes(t.back()));
  EXPECT_EQ(bytes(cos_phi_colour(0)), bytes(t[128]));
  EXPECT_EQ(bytes(cos_phi_colour(7)), bytes(t.back()));
  EXPECT_EQ(bytes(cos_phi_colour(std::nan(""))), bytes(t.front()));
  // viridis is designed with monotonic lightness and small steps: a mistyped entry shows.
  auto luminance = [](const Rgb& c) {
    auto lin = [](float v) { return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f); };
    return 0.2126f * lin(c[0]) + 0.7152f * lin(c[1]) + 0.0722f * lin(c[2]);
  };
  for (std::size_t i = 1; i < t.size(); ++i) {
    EXPECT_GT(luminance(t[i]), luminance(t[i - 1])) << i;
    for (int c = 0; c < 3; ++c) EXPECT_LT(std::abs(t[i][c] - t[i - 1][c]), 0.011f) << i;
  }
}

TEST(BitmapFont, GlyphsAndUtf8) {
  const Glyph& box = glyph(U'\u2603');  // a snowman: not in the font
  for (char32_t c : std::u32string(U"09AZaz+-.=()\u03b1\u03c6\u00b5")) EXPECT_NE(glyph(c), box) << int(c);
  EXPECT_EQ(decode_utf8("cos \u03c6"), U"cos \u03c6");
  EXPECT_EQ(decode_utf8("a\xff" "b"), U"a\ufffd" "b");
  EXPECT_EQ(decode_utf8("\xce"), U"\ufffd");  // cut short
  EXPECT_EQ(text_width("+1", 3), (6 * 2 - 1) * 3);
  EXPECT_EQ(text_width("", 3), 0);
}

// --- frame files --------------------------------------------------------------------

Frame sample_frame() {
  Frame f = frame_of({{1, 2, 3}, {4.5, 5.5, 6.5}, {9, 9, 0.5}}, {{0, 0, 1}, {0.6, 0, -0.8}, {0, 1, 0}});
  f.stage = Stage::alignment;
  f.step = 123456;
  f.t_s = 3.25e-6;
  f.alpha = 0.0666;
  f.lid_m = 11.5 * kD;
  f.field_dir = {0, 0.6, 0.8};
  f.radius_m[1] = 0.55 * kD;
  f.body = {0, 0, 7};
  return f;
}

void expect_same(const Frame& a, const Frame& b) {
  EXPECT_EQ(a.stage, b.stage);
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(a.t_s, b.t_s);
  EXPECT_EQ(a.alpha, b.alpha);
  EXPECT_EQ(a.side_m, b.side_m);
  EXPECT_EQ(a.lid_m, b.lid_m);
  EXPECT_EQ(a.field_dir, b.field_dir);
  EXPECT_EQ(a.centre_m, b.centre_m);
  EXPECT_EQ(a.moment_dir, b.moment_dir);
  EXPECT_EQ(a.radius_m, b.radius_m);
  EXPECT_EQ(a.body, b.body);
}

TEST(FrameFile, RoundTripsBitForBit) {
  const Frame f = sample_frame();
  const std::string bytes = encode_frame(f);
  EXPECT_EQ(bytes.size(), 88u + 3 * 60);
  EXPECT_EQ(bytes.substr(0, 8), "MAGFRAME");
  expect_same(decode_frame(bytes), f);
  expect_same(decode_frame(encode_frame(Frame{})), Frame{});
}

TEST(FrameFile, RefusesWhatIsNotAFrame) {
  const std::string good = encode_frame(sample_frame());
  auto refused = [](const std::string& b, const char* why) {
    try {
      decode_frame(b);
      ADD_FAILURE() << "accepted: " << why;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  refused(good.substr(0, good.size() - 1), "size does not match");
  refused(good + "x", "size does not match");
  refused(good.substr(0, 40), "too short");
  std::string bad = good;
  bad[0] = 'X';
  refused(bad, "not a magalign frame");
  bad = good;
  bad[8] = 2;  // version
  refused(bad, "version 2");
  bad = good;
  bad[12] = 9;  // stage
  refused(bad, "unknown stage");
  bad = good;
  bad[80] = 0x7f, bad[87] = 0x7f;  // a huge sphere count
  refused(bad, "size does not match");
}

TEST(FrameFile, FolderWriteListReadRemove) {
  const auto dir = std::filesystem::temp_directory_path() / ("magalign_frames_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  EXPECT_TRUE(list_frame_files(dir).empty());  // no folder: no frames
  Frame f = sample_frame();
  for (long step : {200L, 5L, 31L}) {
    f.step = step;
    f.t_s = step * 1e-9;
    write_frame_file(dir, f);
  }
  EXPECT_EQ(frame_path(dir, 5).filename(), "frame-0000000005.bin");
  std::ofstream(dir / "notes.txt") << "not a frame";
  const auto list = list_frame_files(dir);
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[0].step, 5);
  EXPECT_EQ(list[1].step, 31);
  EXPECT_EQ(list[2].step, 200);
  EXPECT_EQ(list[2].t_s, 200 * 1e-9);
  EXPECT_EQ(list[2].n_spheres, 3u);
  const Frame back = read_frame_file(list[1].path);
  EXPECT_EQ(back.step, 31);
  expect_same(back, [&] { Frame g = f; g.step = 31, g.t_s = 31 * 1e-9; return g; }());
  std::ofstream(dir / "frame-0000000777.bin") << "garbage";
  EXPECT_THROW(list_frame_files(dir), FileError);
  EXPECT_THROW(read_frame_file(dir / "frame-0000000777.bin"), FileError);
  remove_frame_files(dir);
  EXPECT_TRUE(list_frame_files(dir).empty());
  EXPECT_TRUE(std::filesystem::exists(dir / "notes.txt"));
  std::filesystem::remove_all(dir);
}

// --- scenes -------------------------------------------------------------------------

TEST(BuildScene, ColoursAreCosPhiOnViridis) {
  const double s = std::sqrt(0.5);
  const Frame f = frame_of({{2, 2, 2}, {5, 5, 5}, {8, 8, 8}}, {{0, 0, 1}, {0, 0, -1}, {s, 0, s}});
  const Scene scene = build_scene(f, {});
  ASSERT_EQ(scene.spheres.size(), 3u);
  EXPECT_EQ(scene.spheres[0].colour, cos_phi_colour(1));
  EXPECT_EQ(scene.spheres[1].colour, cos_phi_colour(-1));
  EXPECT_EQ(scene.spheres[2].colour, cos_phi_colour(s));
  EXPECT_FLOAT_EQ(scene.spheres[1].centre[2], 5);  // scene lengths in diameters
  EXPECT_FLOAT_EQ(scene.spheres[1].radius, 0.5f);
  EXPECT_EQ(scene.lines.size(), 12u);   // the container's edges
  ASSERT_EQ(scene.arrows.size(), 1u);   // the field
  EXPECT_EQ(scene.arrows[0].direction, (Vec3f{0, 0, 1}));
  EXPECT_TRUE(scene.colour_bar.show);
  EXPECT_EQ(scene.colour_bar.colours.size(), 256u);

  RenderOptions o;
  o.arrows = true;
  const Scene with_arrows = build_scene(f, o);
  ASSERT_EQ(with_arrows.arrows.size(), 4u);
  EXPECT_EQ(with_arrows.arrows[1].direction, (Vec3f{0, 0, -1}));
  EXPECT_EQ(with_arrows.arrows[1].colour, cos_phi_colour(-1));
}

TEST(BuildScene, FrontViewHasTheFieldInTheImagePlane) {
  const Frame base = frame_of({{5, 5, 5}}, {{0, 0, 1}});
  for (std::array<double, 3> field : {std::array<double, 3>{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {0.6, 0, 0.8}, {0.48, 0.6, 0.64}}) {
    Frame f = base;
    f.field_dir = field;
    RenderOptions o;
    o.view = View::front;
    const Scene s = build_scene(f, o);
    const Vec3f& e = s.camera.eye;
    const Vec3f& t = s.camera.target;
    const double along = (t[0] - e[0]) * field[0] + (t[1] - e[1]) * field[1] + (t[2] - e[2]) * field[2];
    EXPECT_NEAR(along, 0, 1e-4) << field[0] << " " << field[1] << " " << field[2];
    // The field arrow's ends land a good way apart on the image.
    const Scene::Arrow& a = s.arrows.back();
    const Vec3f tip = {a.base[0] + a.length * a.direction[0], a.base[1] + a.length * a.direction[1],
                       a.base[2] + a.length * a.direction[2]};
    const auto p0 = project_to_pixel(s, a.base), p1 = project_to_pixel(s, tip);
    ASSERT_TRUE(p0 && p1);
    EXPECT_GT(std::hypot((*p1)[0] - (*p0)[0], (*p1)[1] - (*p0)[1]), 0.2 * s.viewport.height);
  }
}

TEST(BuildScene, TopViewLooksDownTheZAxis) {
  RenderOptions o;
  o.view = View::top;
  const Scene s = build_scene(frame_of({{5, 5, 5}}, {{0, 0, 1}}), o);
  EXPECT_LT(s.camera.target[2], s.camera.eye[2]);
  EXPECT_FLOAT_EQ(s.camera.eye[0], s.camera.target[0]);
  EXPECT_FLOAT_EQ(s.camera.eye[1], s.camera.target[1]);
  const auto origin = project_to_pixel(s, {0, 0, 0}), far_corner = project_to_pixel(s, {10, 10, 0});
  ASSERT_TRUE(origin && far_corner);
  EXPECT_GT((*far_corner)[0], (*origin)[0]);  // x to the right
  EXPECT_LT((*far_corner)[1], (*origin)[1]);  // y up the image
}

TEST(BuildScene, RefusesBadOptionsNamingTheField) {
  const Frame f = frame_of({{5, 5, 5}}, {{0, 0, 1}});
  auto message = [&](RenderOptions o) {
    try {
      build_scene(f, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  RenderOptions o;
  o.width = 63;
  EXPECT_EQ(message(o), "width must be from 64 to 4096 pixels, got 63");
  o.width = 64, o.height = 4097;
  EXPECT_EQ(message(o), "height must be from 64 to 4096 pixels, got 4097");
  o.height = 64, o.slab_d = -1;
  EXPECT_NE(message(o).find("slab_d"), std::string::npos);
  EXPECT_EQ(parse_view("front"), View::front);
  EXPECT_EQ(parse_view("side"), std::nullopt);
}

// --- rendering ----------------------------------------------------------------------

class EndColours : public ::testing::TestWithParam<View> {};

TEST_P(EndColours, AlignedAndAntiAlignedSpheresShowTheMapsEnds) {
  const Frame f = frame_of({{3, 5, 5}, {7, 5, 5}}, {{0, 0, 1}, {0, 0, -1}});
  RenderOptions o;
  o.view = GetParam();
  o.width = 400, o.height = 300;
  const Scene scene = build_scene(f, o);
  const Image img = renderer().draw(scene);
  const auto yellow = bytes(viridis_table().back()), purple = bytes(viridis_table().front());
  const auto up = pixel(img, *project_to_pixel(scene, scene.spheres[0].centre));
  const auto down = pixel(img, *project_to_pixel(scene, scene.spheres[1].centre));
  // Where the surface faces the camera it shows about 0.91 of its colour plus a highlight.
  EXPECT_LE(distance(up, yellow), 26) << up[0] << " " << up[1] << " " << up[2];
  EXPECT_LE(distance(down, purple), 26) << down[0] << " " << down[1] << " " << down[2];
}

INSTANTIATE_TEST_SUITE_P(Views, EndColours, ::testing::Values(View::iso, View::front, View::top),
                         [](const auto& info) { return std::string(view_name(info.param)); });

TEST(Renderer, EmptySceneIsAllBackground) {
  Scene s;
  s.width = 128, s.height = 96;
  s.background = {0.2f, 0.4f, 0.6f};
  const Image img = renderer().draw(s);
  ASSERT_EQ(img.width, 128);
  ASSERT_EQ(img.height, 96);
  ASSERT_EQ(img.rgba.size(), 128u * 96 * 4);
  for (std::size_t i = 0; i < img.rgba.size(); i += 4)
    ASSERT_TRUE(img.rgba[i] == 51 && img.rgba[i + 1] == 102 && img.rgba[i + 2] == 153 && img.rgba[i + 3] == 255)
        << "pixel " << i / 4;
}

TEST(Renderer, RefusesSizesOutside64To4096) {
  Scene s;
  for (auto [w, h, field] : {std::tuple{63, 100, "width"}, {100, 63, "height"}, {4097, 100, "width"},
                             {100, 5000, "height"}, {0, 0, "width"}}) {
    s.width = w, s.height = h;
    try {
      renderer().draw(s);
      ADD_FAILURE() << w << " x " << h << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(std::string(field) + " must be from 64 to 4096 pixels", 0), 0u) << e.what();
    }
  }
  s.width = 64, s.height = 4096;
  EXPECT_EQ(renderer().draw(s).height, 4096);
}

TEST(Renderer, SlabDropsTheSpheresOutsideIt) {
  // Front view looks along +y: the slab is the layer around y = 5.
  const Frame f = frame_of({{2, 1, 5}, {5, 5, 5}, {8, 9, 5}}, {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}});
  RenderOptions o;
  o.view = View::front;
  o.width = o.height = 256;
  const Scene all = build_scene(f, o);
  o.slab_d = 2;
  const Scene slab = build_scene(f, o);
  ASSERT_EQ(all.spheres.size(), 3u);
  ASSERT_EQ(slab.spheres.size(), 1u);
  EXPECT_FLOAT_EQ(slab.spheres[0].centre[1], 5);
  const Image img = renderer().draw(slab);
  const auto white = bytes(slab.background), yellow = bytes(viridis_table().back());
  EXPECT_EQ(pixel(img, *project_to_pixel(slab, all.spheres[0].centre)), white);
  EXPECT_EQ(pixel(img, *project_to_pixel(slab, all.spheres[2].centre)), white);
  EXPECT_LE(distance(pixel(img, *project_to_pixel(slab, all.spheres[1].centre)), yellow), 26);
}

TEST(Renderer, PngIsValidAndOfTheAskedSize) {
  const Frame f = frame_of({{3, 5, 5}, {7, 5, 5}}, {{0, 0, 1}, {0, 0, -1}});
  RenderOptions o;
  o.width = 320, o.height = 200;
  const Scene scene = build_scene(f, o);
  const Image img = renderer().draw(scene);
  const std::string png = encode_png(img);
  EXPECT_EQ(png.substr(0, 8), "\x89PNG\r\n\x1a\n");
  const DecodedPng d = decode_png(png);
  EXPECT_EQ(d.width, 320);
  EXPECT_EQ(d.height, 200);
  EXPECT_EQ(d.colour_type, PNG_COLOR_TYPE_RGB);
  EXPECT_EQ(d.bit_depth, 8);
  for (int i = 0; i < 320 * 200; ++i)
    ASSERT_TRUE(d.rgb[i * 3] == img.rgba[i * 4] && d.rgb[i * 3 + 1] == img.rgba[i * 4 + 1] &&
                d.rgb[i * 3 + 2] == img.rgba[i * 4 + 2])
        << "pixel " << i;
  const DecodedPng small = decode_png(renderer().png(build_scene(f, {64, 64})));
  EXPECT_EQ(small.width, 64);
  EXPECT_EQ(small.height, 64);
  EXPECT_THROW(encode_png(Image{}), std::runtime_error);
}

TEST(Renderer, OneRendererPerThreadDrawsTheSamePicture) {
  const Frame f = frame_of({{3, 5, 5}, {7, 5, 5}, {5, 5, 8}}, {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}});
  RenderOptions o;
  o.width = o.height = 200;
  const Scene scene = build_scene(f, o);
  const Image reference = renderer().draw(scene);
  Image a, b;
  std::thread ta([&] {
    Renderer r;
    a = r.draw(scene);
  });
  std::thread tb([&] {
    Renderer r;
    b = r.draw(scene);
  });
  ta.join();
  tb.join();
  EXPECT_EQ(a.rgba, reference.rgba);
  EXPECT_EQ(b.rgba, reference.rgba);
  // A Renderer made on one thread also draws on another.
  Image c;
  std::thread([&] { c = renderer().draw(scene); }).join();
  EXPECT_EQ(c.rgba, reference.rgba);
}

}  // namespace
}  // namespace magalign
