// Binary blobs for checkpoints and packings: little-endian raw values, length-prefixed
// arrays. Lossless, so a resumed run continues bit for bit.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "engine.hpp"

namespace magalign {

class BlobWriter {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    raw(&v, sizeof v);
  }
  template <class T>
  void array(const std::vector<T>& a) {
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
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    raw(&v, sizeof v);
    return v;
  }
  template <class T>
  std::vector<T> array() {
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
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
  }
  const std::string& in_;
  size_t pos_ = 0;
};

void write_state(BlobWriter& w, const State& s);
State read_state(BlobReader& r);
void write_summary(BlobWriter& w, const Summary& s);
Summary read_summary(BlobReader& r);

}  // namespace magalign
