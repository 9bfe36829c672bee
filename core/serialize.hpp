// Binary blobs for checkpoints and packings: little-endian raw values, length-prefixed
// arrays. Lossless, so a resumed run continues bit for bit. Only numbers, enums and the
// fixed Eigen vectors go in raw; records are written field by field (serialize.cpp), so a
// field added to one cannot change a stored format unnoticed.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "engine.hpp"

namespace magalign {

// The format of checkpoints and packings. 2: one wall-contact mask per sphere; 3: a dipole
// list; 4: clumps (the shape in packings, State::lb); 5: the per-stage times of the summary
// count contacts and dipoles apart; 6: the dipole forces kept apart in the state
// (State::f_slow, tau_slow); 7: the summary's bulk packing fraction, slices and
// coordination within a gap, t90_stay and the mean alpha of the last 10 % (files of format
// 6 and older read them as unknown: 0, -1 and no slices); 8: every sphere's radius (size
// distributions) in packings and checkpoints, the summary's alpha by size class (older files:
// equal spheres, no classes), in a checkpoint when stage 1's unloading began (older ones:
// not yet), the induced moments' dipolar field in the state (State::b_dip), the moments'
// alpha and magnetisation in the samples and summary, the predicted remanence (older files:
// empty, 0 and -1). Files of formats 4 and 5 are still read (format 4's one pairs
// time is counted as the contacts'; the dipole forces of a format 5 stage 2 state are taken
// out of its forces again when it is resumed).
inline constexpr std::uint32_t kFormatVersion = 8;
inline constexpr std::uint32_t kOldestFormatVersion = 4;

template <class T>
inline constexpr bool kRawValue =
    std::is_arithmetic_v<T> || std::is_enum_v<T> || std::is_same_v<T, Vec3> || std::is_same_v<T, Quat>;

class BlobWriter {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(kRawValue<T>, "write records field by field (serialize.cpp)");
    raw(&v, sizeof v);
  }
  template <class T>
  void array(const std::vector<T>& a) {
    static_assert(kRawValue<T>, "write records field by field (serialize.cpp)");
    pod<std::uint64_t>(a.size());
    raw(a.data(), a.size() * sizeof(T));
  }
  void str(const std::string& s) {
    pod<std::uint64_t>(s.size());
    raw(s.data(), s.size());
  }
  std::string take() { return std::move(out_); }

 private:
  void raw(const void* p, size_t n) { out_.append(static_cast<const char*>(p), n); }
  std::string out_;
};

class BlobReader {
 public:
  explicit BlobReader(const std::string& in) : in_(in) {}
  template <class T>
  T pod() {
    static_assert(kRawValue<T>, "read records field by field (serialize.cpp)");
    T v;
    raw(&v, sizeof v);
    return v;
  }
  template <class T>
  std::vector<T> array() {
    static_assert(kRawValue<T>, "read records field by field (serialize.cpp)");
    const auto n = pod<std::uint64_t>();
    if (n > (in_.size() - pos_) / sizeof(T)) fail();
    std::vector<T> a(n);
    raw(a.data(), n * sizeof(T));
    return a;
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    if (n > in_.size() - pos_) fail();
    std::string s = in_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  bool at_end() const { return pos_ == in_.size(); }

 private:
  [[noreturn]] static void fail() { throw std::invalid_argument("file is truncated or corrupt"); }
  void raw(void* p, size_t n) {
    if (n > in_.size() - pos_) fail();
    if (n == 0) return;  // an empty array's data() may be null, which memcpy may not take
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
  }
  const std::string& in_;
  size_t pos_ = 0;
};

void write_state(BlobWriter& w, const State& s);
State read_state(BlobReader& r, std::uint32_t version = kFormatVersion);
void write_samples(BlobWriter& w, const std::vector<Sample>& series);
std::vector<Sample> read_samples(BlobReader& r, std::uint32_t version = kFormatVersion);
// version: of the file being read.
void write_summary(BlobWriter& w, const Summary& s);
Summary read_summary(BlobReader& r, std::uint32_t version = kFormatVersion);

}  // namespace magalign
