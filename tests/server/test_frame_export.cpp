// The frame in the forms other programs read (docs/rendering.md, "Frames for other
// tools"): the viewer's binary field by field, the extended XYZ header against the
// format's definition (github.com/libAtoms/extxyz: a count line, then key=value pairs with
// Lattice and Properties, whose columns every atom line has in their types), and the
// LAMMPS dump's items. The .vtp, .pvd and dump files are read back by VTK and LAMMPS
// themselves in test_frame_readers.sh.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <map>
#include <regex>
#include <sstream>

#include "colour_map.hpp"
#include "frame_export.hpp"

namespace magalign {
namespace {

Frame sample_frame() {
  Frame f;
  f.stage = Stage::alignment;
  f.step = 1234;
  f.t_s = 2.5e-7;
  f.alpha = 0.25;
  f.side_m = 6e-6, f.lid_m = 9e-6;
  f.field_dir = {0, 0, 2};  // not unit: exported as unit
  f.centre_m = {{1e-6, 2e-6, 3e-6}, {4e-6, 5e-6, 6e-6}, {2e-6, 2e-6, 1e-6}};
  f.moment_dir = {{0, 0, 1}, {0, 0.6, -0.8}, {1, 0, 0}};
  f.radius_m = {5e-7, 5e-7, 5e-7};
  f.body = {0, 0, 1};
  return f;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::vector<std::string> words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

template <class T>
T at(const std::string& b, std::size_t offset) {
  T v;
  std::memcpy(&v, b.data() + offset, sizeof v);  // the format is little-endian, as is this machine
  return v;
}

TEST(FrameExport, TheViewersFrameHoldsTheHeaderColourTableAndArrays) {
  static_assert(std::endian::native == std::endian::little);
  const Frame f = sample_frame();
  const std::string b = export_frame(f, FrameFormat::viewer);
  ASSERT_EQ(b.size(), 1112u + 36 * 3);
  EXPECT_EQ(b.substr(0, 8), "MAGVIEW1");
  EXPECT_EQ(at<std::uint32_t>(b, 8), 3u);
  EXPECT_EQ(at<std::uint32_t>(b, 12), 2u);
  EXPECT_EQ(at<double>(b, 16), 1234);
  EXPECT_EQ(at<double>(b, 24), 2.5e-7);
  EXPECT_EQ(at<double>(b, 32), 0.25);
  EXPECT_DOUBLE_EQ(at<double>(b, 40), 6);  // side in diameters (1 um)
  EXPECT_DOUBLE_EQ(at<double>(b, 48), 9);
  EXPECT_EQ(at<double>(b, 72), 1);  // the field, unit
  EXPECT_DOUBLE_EQ(at<double>(b, 80), 1e-6);
  // The colour table: viridis from cos phi = -1 to +1.
  for (int k : {0, 128, 255})
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(static_cast<unsigned char>(b[88 + 4 * k + c]), std::lround(viridis_table()[k][c] * 255));
  const std::size_t centres = 1112, moments = centres + 36, radii = moments + 36, cosines = radii + 12, bodies = cosines + 12;
  EXPECT_FLOAT_EQ(at<float>(b, centres + 4 * 5), 6);  // sphere 1, z
  EXPECT_FLOAT_EQ(at<float>(b, moments + 4 * 4), 0.6f);
  EXPECT_FLOAT_EQ(at<float>(b, radii), 0.5f);
  EXPECT_FLOAT_EQ(at<float>(b, cosines + 4), -0.8f);
  EXPECT_EQ(at<std::int32_t>(b, bodies + 8), 1);
}

// key=value pairs of an extended XYZ comment line; values may be "quoted".
std::map<std::string, std::string> extxyz_pairs(const std::string& line) {
  std::map<std::string, std::string> out;
  static const std::regex pair(R"re(([A-Za-z_][A-Za-z0-9_]*)=("([^"]*)"|(\S+)))re");
  for (auto it = std::sregex_iterator(line.begin(), line.end(), pair); it != std::sregex_iterator(); ++it)
    out[(*it)[1]] = (*it)[3].matched ? (*it)[3].str() : (*it)[4].str();
  return out;
}

TEST(FrameExport, ExtendedXyzFollowsTheFormatsDefinition) {
  const Frame f = sample_frame();
  const auto lines = lines_of(export_frame(f, FrameFormat::extxyz));
  ASSERT_EQ(lines.size(), 2 + f.centre_m.size());
  EXPECT_EQ(lines[0], "3");
  const auto kv = extxyz_pairs(lines[1]);
  ASSERT_TRUE(kv.count("Lattice") && kv.count("Properties")) << lines[1];
  const auto lattice = words(kv.at("Lattice"));
  ASSERT_EQ(lattice.size(), 9u);
  EXPECT_DOUBLE_EQ(std::stod(lattice[0]), 6e-6);
  EXPECT_DOUBLE_EQ(std::stod(lattice[4]), 6e-6);
  EXPECT_DOUBLE_EQ(std::stod(lattice[8]), 9e-6);
  EXPECT_EQ(kv.at("pbc"), "F F F");
  EXPECT_DOUBLE_EQ(std::stod(kv.at("Time")), 2.5e-7);
  // Properties: name:type:count triples, types S, R, I or L; pos R:3 and species S:1 first.
  std::vector<std::string> props;
  {
    std::string p = kv.at("Properties");
    for (std::size_t s = 0, e; s <= p.size(); s = e + 1) {
      e = p.find(':', s);
      if (e == std::string::npos) e = p.size();
      props.push_back(p.substr(s, e - s));
    }
  }
  ASSERT_EQ(props.size() % 3, 0u) << kv.at("Properties");
  std::vector<char> column_types;
  std::map<std::string, std::size_t> first_column;
  for (std::size_t k = 0; k < props.size(); k += 3) {
    ASSERT_TRUE(std::regex_match(props[k], std::regex("[A-Za-z_][A-Za-z0-9_]*"))) << props[k];
    ASSERT_TRUE(props[k + 1] == "S" || props[k + 1] == "R" || props[k + 1] == "I" || props[k + 1] == "L") << props[k + 1];
    first_column[props[k]] = column_types.size();
    column_types.insert(column_types.end(), std::stoul(props[k + 2]), props[k + 1][0]);
  }
  EXPECT_EQ(props[0] + ":" + props[1] + ":" + props[2], "species:S:1");
  EXPECT_EQ(props[3] + ":" + props[4] + ":" + props[5], "pos:R:3");
  for (const char* name : {"radius", "moment", "cos_phi", "body"}) EXPECT_TRUE(first_column.count(name)) << name;
  for (std::size_t i = 0; i < f.centre_m.size(); ++i) {
    const auto cols = words(lines[2 + i]);
    ASSERT_EQ(cols.size(), column_types.size()) << lines[2 + i];
    for (std::size_t c = 0; c < cols.size(); ++c) {
      std::size_t used = 0;
      if (column_types[c] == 'R') std::stod(cols[c], &used);
      else if (column_types[c] == 'I') std::stol(cols[c], &used);
      else used = cols[c].size();
      EXPECT_EQ(used, cols[c].size()) << "column " << c << " of " << lines[2 + i];
    }
    EXPECT_DOUBLE_EQ(std::stod(cols[first_column["pos"] + 2]), f.centre_m[i][2]);
    EXPECT_DOUBLE_EQ(std::stod(cols[first_column["cos_phi"]]), f.moment_dir[i][2]);
    EXPECT_EQ(std::stol(cols[first_column["body"]]), f.body[i]);
  }
}

TEST(FrameExport, TheLammpsDumpHasItsItemsAndOneLinePerSphere) {
  const Frame f = sample_frame();
  const auto lines = lines_of(export_frame(f, FrameFormat::lammps_dump));
  ASSERT_EQ(lines.size(), 9 + f.centre_m.size());
  EXPECT_EQ(lines[0], "ITEM: TIMESTEP");
  EXPECT_EQ(lines[1], "1234");
  EXPECT_EQ(lines[2], "ITEM: NUMBER OF ATOMS");
  EXPECT_EQ(lines[3], "3");
  EXPECT_EQ(lines[4], "ITEM: BOX BOUNDS ff ff ff");
  EXPECT_EQ(lines[8], "ITEM: ATOMS id mol type x y z radius mux muy muz c_cos_phi");
  EXPECT_EQ(words(lines[10])[0], "2");
  EXPECT_EQ(words(lines[11])[1], "2");  // mol: the body, from 1
  EXPECT_DOUBLE_EQ(std::stod(words(lines[10])[8]), 0.6);
}

TEST(FrameExport, ThePvdCollectionNamesEveryFileWithItsTime) {
  const std::string pvd = pvd_collection({{0, "a.vtp"}, {1.5e-7, "b&c.vtp"}});
  EXPECT_NE(pvd.find("<DataSet timestep=\"0\" group=\"\" part=\"0\" file=\"a.vtp\"/>"), std::string::npos) << pvd;
  EXPECT_NE(pvd.find("timestep=\"1.5e-07\" group=\"\" part=\"0\" file=\"b&amp;c.vtp\""), std::string::npos) << pvd;
  EXPECT_EQ(parse_frame_format("lammps-dump"), FrameFormat::lammps_dump);
  EXPECT_FALSE(parse_frame_format("xyz"));
}

TEST(FrameExport, ArraysOfDifferentLengthsAreRefused) {
  Frame f = sample_frame();
  f.body.pop_back();
  EXPECT_THROW(export_frame(f, FrameFormat::vtp), std::invalid_argument);
}

}  // namespace
}  // namespace magalign
