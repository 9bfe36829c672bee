#include "frame_file.hpp"

#include <algorithm>
#include <bit>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string_view>

#include "result_files.hpp"

namespace magalign {
namespace {

constexpr char kMagic[8] = {'M', 'A', 'G', 'F', 'R', 'A', 'M', 'E'};
constexpr std::size_t kHeaderBytes = 88;     // docs/rendering.md
constexpr std::size_t kBytesPerSphere = 60;  // 3 + 3 + 1 doubles and an int32

// Little-endian whatever the machine.
void put_u64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_f64(std::string& out, double v) { put_u64(out, std::bit_cast<std::uint64_t>(v)); }

class Reader {
 public:
  explicit Reader(std::string_view bytes) : b_(bytes) {}
  std::uint64_t u64() { return uint(8); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(uint(4)); }
  double f64() { return std::bit_cast<double>(u64()); }

 private:
  std::uint64_t uint(int n) {
    if (pos_ + n > b_.size()) throw std::invalid_argument("the frame is cut short");
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(b_[pos_ + i])) << (8 * i);
    pos_ += n;
    return v;
  }
  std::string_view b_;
  std::size_t pos_ = 0;
};

struct Header {
  Stage stage;
  long step;
  double t_s, alpha, side_m, lid_m;
  std::array<double, 3> field_dir;
  std::uint64_t n;
};

Header read_header(Reader& r, std::size_t total_bytes) {
  if (total_bytes < kHeaderBytes) throw std::invalid_argument("too short to be a magalign frame");
  char magic[8];
  const std::uint64_t m = r.u64();
  for (int i = 0; i < 8; ++i) magic[i] = static_cast<char>((m >> (8 * i)) & 0xff);
  if (std::memcmp(magic, kMagic, 8) != 0) throw std::invalid_argument("not a magalign frame");
  const std::uint32_t version = r.u32();
  if (version != kFrameFormatVersion)
    throw std::invalid_argument("frame format version " + std::to_string(version) + ", this build reads " +
                                std::to_string(kFrameFormatVersion));
  Header h;
  const std::uint32_t stage = r.u32();
  if (stage < 1 || stage > 3) throw std::invalid_argument("frame of an unknown stage " + std::to_string(stage));
  h.stage = static_cast<Stage>(stage);
  h.step = static_cast<long>(r.u64());
  h.t_s = r.f64(), h.alpha = r.f64(), h.side_m = r.f64(), h.lid_m = r.f64();
  for (double& d : h.field_dir) d = r.f64();
  h.n = r.u64();
  if (h.n > (total_bytes - kHeaderBytes) / kBytesPerSphere || kHeaderBytes + h.n * kBytesPerSphere != total_bytes)
    throw std::invalid_argument("the frame's size does not match its sphere count");
  return h;
}

}  // namespace

std::string encode_frame(const Frame& f) {
  const std::size_t n = f.centre_m.size();
  if (f.moment_dir.size() != n || f.radius_m.size() != n || f.body.size() != n)
    throw std::invalid_argument("encode_frame: the frame's arrays differ in length");
  std::string out;
  out.reserve(kHeaderBytes + n * kBytesPerSphere);
  out.append(kMagic, 8);
  put_u32(out, kFrameFormatVersion);
  put_u32(out, static_cast<std::uint32_t>(f.stage));
  put_u64(out, static_cast<std::uint64_t>(f.step));
  for (double d : {f.t_s, f.alpha, f.side_m, f.lid_m, f.field_dir[0], f.field_dir[1], f.field_dir[2]}) put_f64(out, d);
  put_u64(out, n);
  for (const auto& c : f.centre_m)
    for (double d : c) put_f64(out, d);
  for (const auto& m : f.moment_dir)
    for (double d : m) put_f64(out, d);
  for (double r : f.radius_m) put_f64(out, r);
  for (int b : f.body) put_u32(out, static_cast<std::uint32_t>(b));
  return out;
}

Frame decode_frame(const std::string& bytes) {
  Reader r(bytes);
  const Header h = read_header(r, bytes.size());
  Frame f;
  f.stage = h.stage;
  f.step = h.step;
  f.t_s = h.t_s, f.alpha = h.alpha, f.side_m = h.side_m, f.lid_m = h.lid_m;
  f.field_dir = h.field_dir;
  const std::size_t n = h.n;
  f.centre_m.resize(n), f.moment_dir.resize(n), f.radius_m.resize(n), f.body.resize(n);
  for (auto& c : f.centre_m)
    for (double& d : c) d = r.f64();
  for (auto& m : f.moment_dir)
    for (double& d : m) d = r.f64();
  for (double& d : f.radius_m) d = r.f64();
  for (int& b : f.body) b = static_cast<int>(r.u32());
  return f;
}

std::filesystem::path frame_path(const std::filesystem::path& frames_dir, long step) {
  char name[40];
  std::snprintf(name, sizeof name, "frame-%010ld.bin", step);
  return frames_dir / name;
}

void write_frame_file(const std::filesystem::path& frames_dir, const Frame& frame) {
  std::error_code ec;
  std::filesystem::create_directories(frames_dir, ec);
  if (ec) throw FileError(frames_dir, "cannot create the frames folder: " + ec.message());
  write_file_atomic(frame_path(frames_dir, frame.step), encode_frame(frame));
}

Frame read_frame_file(const std::filesystem::path& path) {
  try {
    return decode_frame(read_file(path));
  } catch (const std::invalid_argument& e) {
    throw FileError(path, std::string("not a usable frame file: ") + e.what());
  }
}

namespace {

bool is_frame_name(const std::string& name) {
  if (name.size() < 11 || name.rfind("frame-", 0) != 0 || name.substr(name.size() - 4) != ".bin") return false;
  for (std::size_t i = 6; i < name.size() - 4; ++i)
    if (name[i] < '0' || name[i] > '9') return false;
  return true;
}

}  // namespace

std::vector<FrameInfo> list_frame_files(const std::filesystem::path& frames_dir) {
  std::vector<FrameInfo> out;
  std::error_code ec;
  if (!std::filesystem::is_directory(frames_dir, ec)) return out;
  for (const auto& entry : std::filesystem::directory_iterator(frames_dir)) {
    if (!entry.is_regular_file() || !is_frame_name(entry.path().filename().string())) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    std::string head(kHeaderBytes, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    if (!in) throw FileError(entry.path(), "cannot read a frame header (too short, or unreadable)");
    try {
      Reader r(head);
      const Header h = read_header(r, static_cast<std::size_t>(entry.file_size()));
      out.push_back({entry.path(), h.stage, h.step, h.t_s, h.alpha, static_cast<std::size_t>(h.n)});
    } catch (const std::invalid_argument& e) {
      throw FileError(entry.path(), std::string("not a usable frame file: ") + e.what());
    }
  }
  std::sort(out.begin(), out.end(), [](const FrameInfo& a, const FrameInfo& b) {
    return a.stage != b.stage ? a.stage < b.stage : a.step < b.step;
  });
  return out;
}

void remove_frame_files(const std::filesystem::path& frames_dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(frames_dir, ec)) return;
  std::vector<std::filesystem::path> doomed;
  for (const auto& entry : std::filesystem::directory_iterator(frames_dir, ec)) {
    std::string name = entry.path().filename().string();
    if (name.size() > 4 && name.substr(name.size() - 4) == ".tmp") name.resize(name.size() - 4);
    if (is_frame_name(name)) doomed.push_back(entry.path());
  }
  for (const auto& p : doomed) std::filesystem::remove(p, ec);
}

}  // namespace magalign
