// 64-byte aligned float storage for everything the learner hands to Eigen.
#ifndef AACHER_LEARNING_ALIGNED_HPP
#define AACHER_LEARNING_ALIGNED_HPP

#include <cstddef>
#include <new>
#include <vector>

namespace aacher::learning {

// Float storage whose data() is 64-byte aligned. Eigen's vectorised reductions (LayerNorm means, bias
// gradients, losses) sum in an order that depends on the address modulo the packet size, so every buffer the
// learner hands to Eigen is aligned: the same seed then gives the same bits whatever addresses malloc returns.
template <class T>
struct Aligned64 {
  using value_type = T;
  Aligned64() = default;
  template <class U>
  Aligned64(const Aligned64<U> &) {}
  T *allocate(size_t n) { return static_cast<T *>(::operator new(n * sizeof(T), std::align_val_t(64))); }
  void deallocate(T *p, size_t) { ::operator delete(p, std::align_val_t(64)); }
  template <class U>
  bool operator==(const Aligned64<U> &) const { return true; }
};
using AlignedFloats = std::vector<float, Aligned64<float>>;

}  // namespace aacher::learning

#endif
