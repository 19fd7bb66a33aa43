#pragma once
/// Plain byte buffers for messages (migration, ghosts) and checkpoints: trivially copyable values
/// appended and read back in the same order.
#include <cstring>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "dem/core/types.hpp"

namespace dem {

class ByteWriter {
 public:
  explicit ByteWriter(std::vector<char>& buf) : buf_(buf) {}
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const std::size_t o = buf_.size();
    buf_.resize(o + sizeof(T));
    std::memcpy(buf_.data() + o, &v, sizeof(T));
  }
  void put(const Vec3& v) { put(v.x()); put(v.y()); put(v.z()); }
 private:
  std::vector<char>& buf_;
};

class ByteReader {
 public:
  ByteReader(const char* data, std::size_t n) : p_(data), end_(data + n) {}
  explicit ByteReader(const std::vector<char>& b) : ByteReader(b.data(), b.size()) {}
  template <class T>
  T get() {
    if constexpr (std::is_same_v<T, Vec3>) {
      const double a = get<double>(), b = get<double>(), c = get<double>();
      return Vec3(a, b, c);
    } else {
      return get_raw<T>();
    }
  }
  bool done() const { return p_ == end_; }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

 private:
  template <class T>
  T get_raw() {
    static_assert(std::is_trivially_copyable_v<T>);
    if (p_ + sizeof(T) > end_) throw std::runtime_error("ByteReader: message truncated");
    T v;
    std::memcpy(&v, p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  const char* p_;
  const char* end_;
};

}  // namespace dem
