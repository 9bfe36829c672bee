// Draws a Scene off-screen with OSMesa (software llvmpipe: no display, no GPU) and encodes
// PNG. It reads nothing but the Scene.
//
// A Renderer owns one OSMesa context and its buffers. Use it from one thread at a time: its
// context is current on the calling thread during a draw only. For parallel rendering give
// each render thread its own Renderer.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

#include "png_writer.hpp"
#include "scene.hpp"

namespace magalign {

// OSMesa or OpenGL failed (no context, a shader that does not compile, out of memory).
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Renderer {
 public:
  struct Options {
    // Each side drawn this many times larger, then averaged down (anti-aliasing); lowered
    // where the large picture would pass kMaxSupersampledPixels.
    int supersample = 2;
  };
  static constexpr long kMaxSupersampledPixels = 4096L * 4096L;

  Renderer();  // Options{}
  explicit Renderer(Options options);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Throws std::invalid_argument for a size outside kMinImageSide ... kMaxImageSide (the
  // message names width or height and the range), RenderError if drawing fails.
  Image draw(const Scene& scene);
  // draw, then encode_png.
  std::string png(const Scene& scene, int png_level = 3);

  // GL_RENDERER and GL_VERSION of the context, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  std::string gl_description() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace magalign
