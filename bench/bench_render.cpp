// Cost of a picture: build_scene, Renderer::draw (OSMesa llvmpipe) and PNG encoding, for
// beds of N spheres at 1024 x 1024 (and the largest N at 4096 x 4096, where supersampling
// drops to 1). Prints a Markdown table (docs/PERFORMANCE.md quotes it).
//
//   bench_render [--out DIR] [--supersample S] [N ...]        default: 1000 64000, S = 2
//
// The beds are those of bench_dem: a square base 10 sqrt(N / 1000) d wide, spheres one
// diameter apart (slightly jittered) in layers, random moment directions. Each case is
// drawn once to warm up (first-use costs), then `repeats` times; the table gives medians.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "renderer.hpp"
#include "scene.hpp"

using namespace magalign;

namespace {

Frame bed(int n) {
  const double d = 1e-6;
  const int side = std::max(1, static_cast<int>(std::lround(10 * std::sqrt(n / 1000.0))));
  Frame f;
  f.side_m = side * d;
  f.lid_m = (std::ceil(static_cast<double>(n) / (side * side)) + 0.2) * d;
  f.t_s = 1e-5;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> jitter(-0.02, 0.02), u(-1, 1);
  for (int i = 0; i < n; ++i) {
    const int x = i % side, y = i / side % side, z = i / (side * side);
    f.centre_m.push_back({(x + 0.5 + jitter(rng)) * d, (y + 0.5 + jitter(rng)) * d, (z + 0.5 + jitter(rng)) * d});
    double m[3], len = 0;
    do {
      for (double& c : m) c = u(rng);
      len = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]);
    } while (len > 1 || len < 1e-3);
    f.moment_dir.push_back({m[0] / len, m[1] / len, m[2] / len});
    f.radius_m.push_back(0.5 * d);
    f.body.push_back(i);
    f.alpha += m[2] / len / n;
  }
  return f;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes;
  std::string out_dir;
  Renderer::Options ro;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--out" && a + 1 < argc) out_dir = argv[++a];
    else if (arg == "--supersample" && a + 1 < argc) ro.supersample = std::atoi(argv[++a]);
    else sizes.push_back(std::atoi(argv[a]));
  }
  if (sizes.empty()) sizes = {1000, 64000};
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };

  const auto t_ctx = Clock::now();
  Renderer renderer(ro);
  const double context_ms = ms(Clock::now() - t_ctx);
  std::printf("%s; %u hardware threads; %s; supersampling %d x %d; context + shaders %.0f ms\n\n",
              cpu_model().c_str(), std::thread::hardware_concurrency(), renderer.gl_description().c_str(),
              ro.supersample, ro.supersample, context_ms);
  std::printf("| N | size | view | options | build scene ms | draw ms | PNG encode ms | total ms | PNG KiB |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");

  struct Case {
    View view;
    bool arrows;
    double slab_d;
    int side;
  };
  const std::vector<Case> cases = {
      {View::iso, false, 0, 1024}, {View::front, false, 0, 1024}, {View::iso, true, 0, 1024}, {View::front, false, 4, 1024}};
  for (int n : sizes) {
    const Frame frame = bed(n);
    std::vector<Case> these = cases;
    if (n == sizes.back()) these.push_back({View::iso, false, 0, 4096});
    for (const Case& c : these) {
      RenderOptions o;
      o.width = o.height = c.side;
      o.view = c.view;
      o.arrows = c.arrows;
      o.slab_d = c.slab_d;
      const int repeats = n > 10000 || c.side > 1024 ? 3 : 7;
      std::vector<double> build, draw, encode, total;
      std::string png;
      for (int r = 0; r <= repeats; ++r) {
        const auto t0 = Clock::now();
        const Scene scene = build_scene(frame, o);
        const auto t1 = Clock::now();
        const Image img = renderer.draw(scene);
        const auto t2 = Clock::now();
        png = encode_png(img);
        const auto t3 = Clock::now();
        if (r == 0) continue;  // warm-up
        build.push_back(ms(t1 - t0)), draw.push_back(ms(t2 - t1)), encode.push_back(ms(t3 - t2));
        total.push_back(ms(t3 - t0));
      }
      std::string opts = c.arrows ? "arrows" : c.slab_d > 0 ? "slab 4 d" : "-";
      std::printf("| %d | %d | %s | %s | %.1f | %.0f | %.0f | %.0f | %.0f |\n", n, c.side, view_name(c.view), opts.c_str(),
                  median(build), median(draw), median(encode), median(total), png.size() / 1024.0);
      std::fflush(stdout);
      if (!out_dir.empty()) {
        std::string name = out_dir + "/bench-" + std::to_string(n) + "-" + std::to_string(c.side) + "-" + view_name(c.view) +
                           (c.arrows ? "-arrows" : "") + (c.slab_d > 0 ? "-slab" : "") + ".png";
        std::ofstream(name, std::ios::binary) << png;
      }
    }
  }
  return 0;
}
