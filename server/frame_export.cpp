#include "frame_export.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>

#include "colour_map.hpp"

namespace magalign {
namespace {

using V3 = std::array<double, 3>;

void check_lengths(const Frame& f) {
  const std::size_t n = f.centre_m.size();
  if (f.moment_dir.size() != n || f.radius_m.size() != n || f.body.size() != n)
    throw std::invalid_argument("the frame's arrays differ in length");
}

V3 unit_field(const Frame& f) {
  const double n = std::sqrt(f.field_dir[0] * f.field_dir[0] + f.field_dir[1] * f.field_dir[1] +
                             f.field_dir[2] * f.field_dir[2]);
  if (!(n > 1e-12) || !std::isfinite(n)) return {0, 0, 1};
  return {f.field_dir[0] / n, f.field_dir[1] / n, f.field_dir[2] / n};
}

double cos_phi(const Frame& f, const V3& field, std::size_t i) {
  const auto& m = f.moment_dir[i];
  return m[0] * field[0] + m[1] * field[1] + m[2] * field[2];
}

// The mean sphere diameter: the length unit of the viewer (and of the PNG scenes).
double diameter_m(const Frame& f) {
  double sum = 0;
  for (double r : f.radius_m) sum += r;
  return sum > 0 ? 2 * sum / static_cast<double>(f.radius_m.size()) : f.side_m > 0 ? f.side_m / 10 : 1.0;
}

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_f64(std::string& out, double v) {
  const auto u = std::bit_cast<std::uint64_t>(v);
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
}
void put_f32(std::string& out, double v) { put_u32(out, std::bit_cast<std::uint32_t>(static_cast<float>(v))); }

// docs/rendering.md, "The viewer's frame": an 88-byte header, the colour table of cos phi
// (256 RGBA8 entries, -1 to +1), then float32 centres, moment directions, radii, cos phi and
// int32 bodies, each array whole.
std::string viewer_frame(const Frame& f) {
  const std::size_t n = f.centre_m.size();
  const V3 field = unit_field(f);
  const double unit = diameter_m(f);
  std::string out;
  out.reserve(1112 + 36 * n);
  out.append("MAGVIEW1", 8);
  put_u32(out, static_cast<std::uint32_t>(n));
  put_u32(out, static_cast<std::uint32_t>(f.stage));
  for (double d : {static_cast<double>(f.step), f.t_s, f.alpha, f.side_m / unit, f.lid_m / unit, field[0], field[1],
                   field[2], unit})
    put_f64(out, d);
  for (const Rgb& c : viridis_table()) {
    for (float x : c) out.push_back(static_cast<char>(std::lround(std::clamp(x, 0.0f, 1.0f) * 255)));
    out.push_back(static_cast<char>(255));
  }
  for (const auto& c : f.centre_m)
    for (double d : c) put_f32(out, d / unit);
  for (const auto& m : f.moment_dir)
    for (double d : m) put_f32(out, d);
  for (double r : f.radius_m) put_f32(out, r / unit);
  for (std::size_t i = 0; i < n; ++i) put_f32(out, cos_phi(f, field, i));
  for (int b : f.body) put_u32(out, static_cast<std::uint32_t>(b));
  return out;
}

void append(std::string& out, const char* fmt, auto... args) {
  char buf[256];
  const int len = std::snprintf(buf, sizeof buf, fmt, args...);
  out.append(buf, static_cast<std::size_t>(std::max(0, std::min(len, static_cast<int>(sizeof buf) - 1))));
}

// Extended XYZ (the definition of ASE and OVITO, github.com/libAtoms/extxyz): the count, a
// comment line of key=value pairs with Lattice and Properties, one line per sphere.
std::string extxyz(const Frame& f) {
  const std::size_t n = f.centre_m.size();
  const V3 field = unit_field(f);
  std::string out;
  out.reserve(200 + 150 * n);
  append(out, "%zu\n", n);
  append(out, "Lattice=\"%.9g 0 0 0 %.9g 0 0 0 %.9g\" ", f.side_m, f.side_m, f.lid_m);
  out += "Properties=species:S:1:pos:R:3:radius:R:1:moment:R:3:cos_phi:R:1:body:I:1 ";
  append(out, "Time=%.9g step=%ld stage=%s alpha=%.9g field=\"%.9g %.9g %.9g\" pbc=\"F F F\"\n", f.t_s, f.step,
         stage_name(f.stage), f.alpha, field[0], field[1], field[2]);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& c = f.centre_m[i];
    const auto& m = f.moment_dir[i];
    append(out, "P %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %d\n", c[0], c[1], c[2], f.radius_m[i], m[0], m[1], m[2],
           cos_phi(f, field, i), f.body[i]);
  }
  return out;
}

// LAMMPS `dump custom` text (docs.lammps.org/dump.html), fixed walls: bounds "ff".
std::string lammps_dump(const Frame& f) {
  const std::size_t n = f.centre_m.size();
  const V3 field = unit_field(f);
  std::string out;
  out.reserve(300 + 150 * n);
  append(out, "ITEM: TIMESTEP\n%ld\nITEM: NUMBER OF ATOMS\n%zu\n", f.step, n);
  append(out, "ITEM: BOX BOUNDS ff ff ff\n0 %.9g\n0 %.9g\n0 %.9g\n", f.side_m, f.side_m, f.lid_m);
  out += "ITEM: ATOMS id mol type x y z radius mux muy muz c_cos_phi\n";
  for (std::size_t i = 0; i < n; ++i) {
    const auto& c = f.centre_m[i];
    const auto& m = f.moment_dir[i];
    append(out, "%zu %d 1 %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", i + 1, f.body[i] + 1, c[0], c[1], c[2],
           f.radius_m[i], m[0], m[1], m[2], cos_phi(f, field, i));
  }
  return out;
}

// VTK XML PolyData, ASCII (vtk.org/Wiki/VTK_XML_Formats): the spheres as points with one
// vertex cell each, their data as point data, the time as field data.
std::string vtp(const Frame& f) {
  const std::size_t n = f.centre_m.size();
  const V3 field = unit_field(f);
  std::string out;
  out.reserve(2000 + 160 * n);
  out += "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
         "header_type=\"UInt64\">\n<PolyData>\n<FieldData>\n";
  append(out, "<DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">%.9g</DataArray>\n",
         f.t_s);
  append(out, "<DataArray type=\"Float64\" Name=\"alpha\" NumberOfTuples=\"1\" format=\"ascii\">%.9g</DataArray>\n",
         f.alpha);
  append(out, "<DataArray type=\"Int64\" Name=\"step\" NumberOfTuples=\"1\" format=\"ascii\">%ld</DataArray>\n", f.step);
  append(out,
         "<DataArray type=\"Float64\" Name=\"field\" NumberOfComponents=\"3\" NumberOfTuples=\"1\" "
         "format=\"ascii\">%.9g %.9g %.9g</DataArray>\n",
         field[0], field[1], field[2]);
  append(out, "</FieldData>\n<Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"%zu\">\n", n, n);
  out += "<PointData Scalars=\"cos_phi\" Vectors=\"moment\">\n";
  out += "<DataArray type=\"Int64\" Name=\"id\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) append(out, "%zu\n", i + 1);
  out += "</DataArray>\n<DataArray type=\"Int32\" Name=\"body\" format=\"ascii\">\n";
  for (int b : f.body) append(out, "%d\n", b);
  out += "</DataArray>\n<DataArray type=\"Float64\" Name=\"radius\" format=\"ascii\">\n";
  for (double r : f.radius_m) append(out, "%.9g\n", r);
  out += "</DataArray>\n<DataArray type=\"Float64\" Name=\"moment\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (const auto& m : f.moment_dir) append(out, "%.9g %.9g %.9g\n", m[0], m[1], m[2]);
  out += "</DataArray>\n<DataArray type=\"Float64\" Name=\"cos_phi\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) append(out, "%.9g\n", cos_phi(f, field, i));
  out += "</DataArray>\n</PointData>\n<Points>\n";
  out += "<DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (const auto& c : f.centre_m) append(out, "%.9g %.9g %.9g\n", c[0], c[1], c[2]);
  out += "</DataArray>\n</Points>\n<Verts>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) append(out, "%zu\n", i);
  out += "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) append(out, "%zu\n", i + 1);
  out += "</DataArray>\n</Verts>\n</Piece>\n</PolyData>\n</VTKFile>\n";
  return out;
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace

const char* frame_format_name(FrameFormat f) {
  switch (f) {
    case FrameFormat::viewer: return "viewer";
    case FrameFormat::extxyz: return "extxyz";
    case FrameFormat::lammps_dump: return "lammps-dump";
    case FrameFormat::vtp: return "vtp";
  }
  return "?";
}

std::optional<FrameFormat> parse_frame_format(std::string_view name) {
  for (FrameFormat f : {FrameFormat::viewer, FrameFormat::extxyz, FrameFormat::lammps_dump, FrameFormat::vtp})
    if (name == frame_format_name(f)) return f;
  return std::nullopt;
}

const char* frame_format_extension(FrameFormat f) {
  switch (f) {
    case FrameFormat::viewer: return "bin";
    case FrameFormat::extxyz: return "xyz";
    case FrameFormat::lammps_dump: return "dump";
    case FrameFormat::vtp: return "vtp";
  }
  return "?";
}

// With a charset and not text/*: httplib 0.11 would compress text/* and a bare
// application/xml with brotli at its slowest quality (seconds for a bed of 10^4 spheres).
const char* frame_format_media_type(FrameFormat f) {
  switch (f) {
    case FrameFormat::viewer: return "application/octet-stream";
    case FrameFormat::vtp: return "application/xml; charset=utf-8";
    case FrameFormat::extxyz: return "chemical/x-xyz; charset=utf-8";
    case FrameFormat::lammps_dump: return "application/octet-stream";
  }
  return "application/octet-stream";
}

std::string export_frame(const Frame& frame, FrameFormat format) {
  check_lengths(frame);
  switch (format) {
    case FrameFormat::viewer: return viewer_frame(frame);
    case FrameFormat::extxyz: return extxyz(frame);
    case FrameFormat::lammps_dump: return lammps_dump(frame);
    case FrameFormat::vtp: return vtp(frame);
  }
  throw std::invalid_argument("unknown frame format");
}

std::string pvd_collection(const std::vector<std::pair<double, std::string>>& files) {
  std::string out = "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
                    "<Collection>\n";
  for (const auto& [t, name] : files)
    append(out, "<DataSet timestep=\"%.9g\" group=\"\" part=\"0\" file=\"%s\"/>\n", t, xml_escape(name).c_str());
  out += "</Collection>\n</VTKFile>\n";
  return out;
}

}  // namespace magalign
