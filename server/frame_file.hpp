// Frames on disk: DIR/frames/frame-STEP.bin, one Frame (positions and moment directions of
// every sphere at one instant) per file, in the small versioned binary format described in
// docs/rendering.md. The renderer's input for `magalign render`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "simulation.hpp"

namespace magalign {

inline constexpr std::uint32_t kFrameFormatVersion = 1;

std::string encode_frame(const Frame& frame);
// Throws std::invalid_argument saying what is wrong (not a frame, another version, wrong
// size, array lengths that disagree).
Frame decode_frame(const std::string& bytes);

// What a frame file's header says, without its arrays.
struct FrameInfo {
  std::filesystem::path path;
  Stage stage = Stage::alignment;
  long step = 0;
  double t_s = 0, alpha = 0;
  std::size_t n_spheres = 0;
};

// frames_dir / "frame-<step, 10 digits>.bin"
std::filesystem::path frame_path(const std::filesystem::path& frames_dir, long step);
// Creates frames_dir if needed; writes to a temp name, then renames. Throws FileError.
void write_frame_file(const std::filesystem::path& frames_dir, const Frame& frame);
// Throws FileError if the file cannot be read or is not a frame file.
Frame read_frame_file(const std::filesystem::path& path);
// The frame files of a folder (frame-*.bin), by step; none if the folder does not exist.
// Throws FileError for a file that cannot be read or is not a frame file.
std::vector<FrameInfo> list_frame_files(const std::filesystem::path& frames_dir);
// Removes the frame files of a folder (and half-written ones), not the folder.
void remove_frame_files(const std::filesystem::path& frames_dir);

}  // namespace magalign
