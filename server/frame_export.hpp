// A stored frame in the forms other programs read (docs/rendering.md, "Frames for other
// tools"): the dashboard's 3D viewer (a compact little-endian binary), extended XYZ (OVITO,
// ASE), LAMMPS `dump custom` (OVITO, LAMMPS read_dump) and VTK XML PolyData (.vtp,
// ParaView), with a .pvd collection for a time series. Lengths are in metres in the files
// for other tools, in particle diameters in the viewer's form.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "simulation.hpp"

namespace magalign {

enum class FrameFormat { viewer, extxyz, lammps_dump, vtp };
inline constexpr const char* kFrameFormatNames = "viewer, extxyz, lammps-dump, vtp";
const char* frame_format_name(FrameFormat f);
std::optional<FrameFormat> parse_frame_format(std::string_view name);
// "xyz", "dump", "vtp", "bin"
const char* frame_format_extension(FrameFormat f);
const char* frame_format_media_type(FrameFormat f);

// The frame in the given form. Throws std::invalid_argument if its arrays differ in length.
std::string export_frame(const Frame& frame, FrameFormat format);

// A ParaView collection (.pvd) of (stage time in seconds, file name relative to the .pvd).
std::string pvd_collection(const std::vector<std::pair<double, std::string>>& files);

}  // namespace magalign
