// Little helpers to write and read the checkpoint's binary fields (native little-endian, as the targets are).
#ifndef AACHER_LEARNING_BYTES_HPP
#define AACHER_LEARNING_BYTES_HPP

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace aacher::learning::bytes {

inline void put_bytes(std::vector<uint8_t> &out, const void *p, size_t n) {
  if (n == 0) return;
  const size_t at = out.size();
  out.resize(at + n);
  std::memcpy(out.data() + at, p, n);
}
template <class T>
void put(std::vector<uint8_t> &out, const T &v) {
  put_bytes(out, &v, sizeof(T));
}
template <class T>
void put_array(std::vector<uint8_t> &out, const T *v, size_t n) {
  put<uint64_t>(out, n);
  put_bytes(out, v, n * sizeof(T));
}
inline void put_string(std::vector<uint8_t> &out, const std::string &s) { put_array(out, s.data(), s.size()); }

// Reads fields from data[pos..size); any read past the end throws "truncated".
struct Reader {
  const uint8_t *data;
  size_t size;
  size_t pos;
  void need(size_t n) {
    if (n > size || pos > size - n) throw std::runtime_error("file is truncated");
  }
  template <class T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, data + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  template <class T, class Vec = std::vector<T>>
  Vec get_array(size_t expect = SIZE_MAX) {
    const uint64_t n = get<uint64_t>();
    if (expect != SIZE_MAX && n != expect)
      throw std::runtime_error("a block has " + std::to_string(n) + " values where " + std::to_string(expect) +
                               " were expected");
    if (n > (size - pos) / sizeof(T)) throw std::runtime_error("file is truncated");
    Vec v(n);
    if (n > 0) std::memcpy(v.data(), data + pos, n * sizeof(T));  // an empty vector's data() may be null
    pos += n * sizeof(T);
    return v;
  }
  std::string get_string() {
    const auto v = get_array<char>();
    return std::string(v.begin(), v.end());
  }
};

}  // namespace aacher::learning::bytes

#endif
