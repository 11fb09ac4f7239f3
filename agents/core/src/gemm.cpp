#include "gemm.hpp"

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace aacher::learning::detail {

namespace {

// Per-thread packing buffers, grown to the largest block seen, 64-byte aligned (Eigen's packets need it).
struct Scratch {
  std::vector<float> store[2];
  float *get(int which, size_t n) {
    std::vector<float> &s = store[which];
    if (s.size() < n + 16) s.resize(n + 16);
    const auto a = reinterpret_cast<uintptr_t>(s.data());
    return reinterpret_cast<float *>((a + 63) & ~uintptr_t(63));
  }
};

Scratch &scratch() {
  thread_local Scratch s;
  return s;
}

class Blocking : public Eigen::internal::level3_blocking<float, float> {
 public:
  Blocking(long m, long n, long k) {
    m_mc = m;
    m_nc = n;
    m_kc = k;
    Eigen::internal::computeProductBlockingSizes<float, float, 1, Eigen::Index>(m_kc, m_mc, m_nc, Eigen::Index(1));
    m_blockA = scratch().get(0, size_t(m_mc) * size_t(m_kc));
    m_blockB = scratch().get(1, size_t(m_kc) * size_t(m_nc));
  }
};

template <int LhsOrder, int RhsOrder>
void run(long m, long n, long k, const float *A, long lda, const float *B, long ldb, float *C, long ldc) {
  Blocking blocking(m, n, k);
  Eigen::internal::general_matrix_matrix_product<long, float, LhsOrder, false, float, RhsOrder, false, Eigen::ColMajor,
                                                 1>::run(m, n, k, A, lda, B, ldb, C, 1, ldc, 1.0f, blocking, nullptr);
}

}  // namespace

void gemm(bool ta, bool tb, long m, long n, long k, const float *A, long lda, const float *B, long ldb, float *C,
          long ldc) {
  if (m == 0 || n == 0 || k == 0) return;
  // A transposed column-major matrix is a row-major one with the same leading dimension.
  constexpr int Col = Eigen::ColMajor, Row = Eigen::RowMajor;
  if (!ta && !tb)
    run<Col, Col>(m, n, k, A, lda, B, ldb, C, ldc);
  else if (ta && !tb)
    run<Row, Col>(m, n, k, A, lda, B, ldb, C, ldc);
  else if (!ta && tb)
    run<Col, Row>(m, n, k, A, lda, B, ldb, C, ldc);
  else
    run<Row, Row>(m, n, k, A, lda, B, ldb, C, ldc);
}

}  // namespace aacher::learning::detail
